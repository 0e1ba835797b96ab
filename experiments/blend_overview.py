"""The hand-off .blend seen in Blender from a second camera (the README picture).

`sunlit insert --blend` on a rendered courtyard, then the saved file opened in Blender and seen from
a second camera beside the photo's, so its Z-up world shows: the ground at z = 0 (a 0.5 m grid drawn
on it, the ground itself grey), the world axes at the object's foot (X red, Y green, Z blue), the
photo's camera as a yellow frustum from its centre (the ball) at its height with a line down to its
foot, the object, and the scene's own geometry textured with the photo. Left the composite sunlit
wrote, right the overview.

    .venv/bin/python experiments/blend_overview.py --out /tmp/blend_overview   # ~1 min on 2 cores

Writes docs/images/blend_zup.jpg and prints what Blender's own data says (camera height, lens, shift,
the ground's largest |z|); the drawing is `sunlit.render.render_blend_overview`. The re-render's
numbers are in docs/benchmarks.md, "The Z-up .blend and fSpy cameras". The overview's extra objects
are added in memory; the .blend on disk is the one `sunlit insert` wrote.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PICTURE = ROOT / "docs" / "images" / "blend_zup.jpg"


def make_blend(out: Path, size: int = 256) -> tuple[Path, Path]:
    from sunlit.bench.synthetic import demo_scene, insertion_pixel, render_scene_folder
    from sunlit.cli import main
    from sunlit.data import bundled_mesh
    from sunlit.io.scene_folder import write_scene_folder
    spec = demo_scene(size, size * 3 // 4, samples=16)
    folder = out / "scene"
    if not (folder / "camera.json").is_file():
        write_scene_folder(folder, render_scene_folder(spec))
    col, row = insertion_pixel(spec)
    comp = out / "composite.png"
    assert main(["insert", "--scene", str(folder), "--object", str(bundled_mesh()), "--at", f"{col},{row}",
                 "--height", "0.45", "--rotate", "30", "--samples", "32", "-o", str(comp),
                 "--blend", str(out / "scene.blend")]) == 0
    return out / "scene.blend", comp


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--picture", type=Path, default=PICTURE)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    blend, comp = make_blend(args.out)
    from sunlit.render import render_blend_overview
    facts = render_blend_overview(blend, args.out / "overview.png")
    import cv2
    a, b = cv2.imread(str(comp)), cv2.imread(str(args.out / "overview.png"))
    a = cv2.resize(a, (round(a.shape[1] * b.shape[0] / a.shape[0]), b.shape[0]), interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(args.picture), np.concatenate([a, b], axis=1), [cv2.IMWRITE_JPEG_QUALITY, 88])
    print(json.dumps(facts))


if __name__ == "__main__":
    main()
