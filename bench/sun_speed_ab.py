"""Sun estimation at 1024 px before / after a change of the screen-space march, interleaved in one run,
on the first 5 benchmark cases upsampled as bench/estimation_speed.py does; the "before" march is a
file holding the old sunlit/geometry/screen_space.py (e.g. ``git show REV:sunlit/geometry/screen_space.py``).

    git show b877ad6:sunlit/geometry/screen_space.py > /tmp/screen_space_old.py
    .venv/bin/python bench/sun_speed_ab.py bench_out/indoor512 /tmp/screen_space_old.py
"""
import importlib.util
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from estimation_speed import upsampled_scene

from sunlit.geometry import screen_space as ss
from sunlit.geometry.plane import plane_at, receiver_pixels
from sunlit.io.scene_folder import load_scene_folder
from sunlit.lighting.sun_estimation import estimate_sun


def main(bench: Path, old_file: Path, repeats: int = 3):
    td = Path(tempfile.mkdtemp())
    args = []
    for c in sorted(bench.glob("case_*"))[:5]:
        at = upsampled_scene(c, 1024, td / c.name)
        sc = load_scene_folder(td / c.name)
        plane = plane_at(sc.camera, sc.depth, sc.normal, (at[0] + 0.5, at[1] + 0.5))[0]
        args.append((sc, plane, receiver_pixels(sc.camera, sc.depth, plane)))
    spec = importlib.util.spec_from_file_location("screen_space_before", old_file)
    old = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(old)
    marches = {"before": old.DepthField.march, "after": ss.DepthField.march}
    res, outs = {k: [] for k in marches}, {}
    for _ in range(repeats):
        for name, fn in marches.items():
            ss.DepthField.march = fn
            for i, (sc, plane, rec) in enumerate(args):
                t = time.perf_counter()
                est = estimate_sun(sc.camera, sc.depth, sc.normal, sc.shading, plane.normal, envmap=sc.envmap,
                                   receiver=rec, point=plane.point)
                res[name].append(time.perf_counter() - t)
                outs.setdefault((name, i), est.direction)
    same = all(np.array_equal(outs[("before", i)], outs[("after", i)]) for i in range(len(args)))
    b, a = statistics.median(res["before"]), statistics.median(res["after"])
    print(f"sun estimate at 1024 px, {len(args)} cases x {repeats}, interleaved: before {b:.3f} s "
          f"(max {max(res['before']):.3f}), after {a:.3f} s (max {max(res['after']):.3f}), ratio {a / b:.2f}; "
          f"identical directions: {same}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
