"""The calibration's up on benchmark cases: each case's photo calibrated alone and its up compared with
case.json's ``up_cam`` (the generator's).

    python experiments/calibration_up_eval.py BENCH [BENCH ...] [--known-focal]

``--known-focal``: the case's camera.json K given (as `geometry`-like runs with EXIF have it); otherwise the
focal length from the lines, as in image mode. Prints each case's up error, pitch and the true pitch, and the
median / mean / share within 3 and 10 deg. Fills docs/benchmarks.md, "Which axis is up: cameras looking down
past 45°".
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    from sunlit.errors import SunlitError
    from sunlit.geometry.directions import angular_error_deg
    from sunlit.geometry.vanishing import calibrate, pitch_deg
    from sunlit.io.images import read_image
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bench", type=Path, nargs="+")
    ap.add_argument("--known-focal", action="store_true")
    a = ap.parse_args(argv)
    errs = []
    for root in a.bench:
        for c in sorted(root.glob("case_*")):
            up_true = np.array(json.loads((c / "case.json").read_text())["up_cam"])
            K = np.array(json.loads((c / "scene" / "camera.json").read_text())["K"]) if a.known_focal else None
            try:
                cal = calibrate(read_image(c / "scene" / "image.exr"), K=K)
            except SunlitError as exc:
                print(f"{root.name} {c.name} refused: {exc}")
                errs.append(180.0)
                continue
            e = float(angular_error_deg(cal.up, up_true))
            errs.append(e)
            print(f"{root.name} {c.name} up error {e:.1f} deg, pitch {pitch_deg(cal.up):.1f} (true "
                  f"{pitch_deg(up_true):.1f})")
    e = np.array(errs)
    print(f"median {np.median(e):.2f} mean {e.mean():.2f} within 3 deg {np.mean(e < 3):.0%} within 10 deg "
          f"{np.mean(e < 10):.0%} max {e.max():.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
