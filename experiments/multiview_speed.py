"""Seconds per step of `sunlit intrinsics` on one view after the reconstruction.

`--sky perez --sun auto` (issue 29 item 5), the reconstruction done once and reused (pickled to ``--cache``) so that the
steps after it can be timed and profiled again and again on the same points.

Fills docs/benchmarks.md, section "Multi-view rich intrinsics at 3.2 MP (issue 29 item 5; ...)":

    .venv/bin/python experiments/multiview_speed.py PHOTOS --view DSC_6470.jpg --cache /tmp/rec.pkl \
        [--repeats 2] [--profile out.prof]

Prints the stages' seconds per repeat (geometry, illumination with the sky and the sun's direction,
§6's visibility, §7's propagation of the view) and their sum, "decomposition after reconstruction": wall
seconds, and "cpu": this process's CPU seconds (`time.process_time`, what a shared machine can compare).
"""
from __future__ import annotations

import argparse
import pickle
import statistics
import time
from pathlib import Path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("photos", type=Path)
    ap.add_argument("--view", required=True)
    ap.add_argument("--cache", type=Path, required=True, help="the reconstruction's pickle (made when missing)")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--profile", type=Path, help="cProfile the first repeat into this file")
    ap.add_argument("--dump-view", type=Path, help="pickle layers_for_view's arguments (the first repeat's)")
    a = ap.parse_args(argv)

    import sunlit.pipelines.rich_intrinsics as ri
    from sunlit.options import IntrinsicsRequest
    req = IntrinsicsRequest(photos=a.photos, output=Path("/nonexistent"), sky="perez", sun="auto",
                            views=(a.view,), progress=False)
    if a.cache.exists():
        rec_up = pickle.loads(a.cache.read_bytes())
    else:
        t0 = time.perf_counter()
        rec_up = ri.reconstruct_step(req)
        print(f"reconstruction {time.perf_counter() - t0:.1f} s")
        import dataclasses
        rec_up = (dataclasses.replace(rec_up[0], colmap=None), rec_up[1])     # pycolmap's model: not picklable
        a.cache.write_bytes(pickle.dumps(rec_up))
    original, original_layers = ri.reconstruct_step, ri.layers_for_view
    if a.dump_view:
        def dumping(*args, **kw):
            if not a.dump_view.exists():
                a.dump_view.write_bytes(pickle.dumps((args, kw)))
            return original_layers(*args, **kw)
        ri.layers_for_view = dumping
    rows = []
    try:
        for r in range(a.repeats):
            rec, up = pickle.loads(a.cache.read_bytes())         # fresh: geometry_step edits the visibility
            ri.reconstruct_step = lambda req, _r=(rec, up): _r
            t, last = {}, [time.perf_counter(), time.process_time()]

            def stage(name, t=t, last=last):
                now = time.perf_counter(), time.process_time()
                t[name], t[name + " cpu"] = now[0] - last[0], now[1] - last[1]
                last[:] = now
            if a.profile and r == 0:
                import cProfile
                prof = cProfile.Profile()
                prof.enable()
                ri.run_method(req, None, stage)
                prof.disable()
                prof.dump_stats(str(a.profile))
            else:
                ri.run_method(req, None, stage)
            t.pop("reconstruction", None)
            t.pop("reconstruction cpu", None)
            wall = {k: v for k, v in t.items() if not k.endswith(" cpu")}
            t["after reconstruction"] = sum(wall.values())
            t["after reconstruction cpu"] = sum(v for k, v in t.items() if k.endswith(" cpu"))
            rows.append(t)
            print(f"repeat {r}: " + ", ".join(f"{k} {v:.1f}" for k, v in t.items()), flush=True)
    finally:
        ri.reconstruct_step, ri.layers_for_view = original, original_layers
    print("median: " + ", ".join(f"{k} {statistics.median(t[k] for t in rows):.1f}" for k in rows[0]))
    rec, _ = rec_up
    v = rec.views[rec.view(a.view)]
    print(f"view {v.name}: {v.image.shape[1]} x {v.image.shape[0]}; points {len(rec.points)}")


if __name__ == "__main__":
    main()
