"""`sunlit bench run --method rich-intrinsics` checked by an independent reader: every view's reflectance
si-MSE and sun IoU (the method's and the single view's) recomputed from the layers the run saved
(`results/rich-intrinsics[-noprobe]/layers/`) against the case's truth, the documented lit rule written
again here, and the summary's reflectance ratio from the rows. Prints the largest differences from
results.json; exits 1 when one is over 1e-5 (relative, si-MSE) or 1e-9 (IoU).

It stands where a unit test cannot: COLMAP registers no two views of a test-sized (128 px) foliage case,
so the harness is checked on a made benchmark (240 px), e.g. (docs/benchmarks.md, "Casters the proxy
lacks"):

    .venv/bin/python experiments/multiview_run_check.py /work/bench/mv_foliage
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def lit(S, cos, valid):
    """The documented rule: S / cos over its scale (the median above a fifth of its 99th percentile)
    above 0.5, where cos > 0.1."""
    r = np.where(cos > 0.1, S.mean(axis=2) / np.maximum(cos, 1e-3), 0.0)
    ref = r[valid & (cos > 0.1)]
    k = np.median(ref[ref > 0.2 * np.percentile(ref, 99)])
    return valid & (cos > 0.1) & (r > 0.5 * k)


def check(root: Path, name: str) -> dict:
    from sunlit.bench.metrics import si_mse
    from sunlit.io.images import read_image
    from sunlit.io.scene_folder import load_scene_folder
    out = root / "results" / name
    res = json.loads((out / "results.json").read_text())
    worst = {"si_mse_rel": 0.0, "iou_abs": 0.0}
    for row in res["views"]:
        case = root / row["case"]
        view = row["view"].rsplit(".", 1)[0]
        E = np.mean(json.loads((case / "case.json").read_text())["sun_irradiance_rgb"])
        tf = load_scene_folder(case / "truth" / view)
        valid = tf.depth > 0
        cos = np.clip(tf.normal @ np.asarray(tf.lighting["sun_direction"]), 0, None)
        truth_lit = valid & (cos > 0.1) & (tf.shading_sun.mean(axis=2) > 0.5 * E * cos / np.pi)
        d = out / "layers" / row["case"] / view
        for meth, R, S in (("method", "reflectance.exr", "sun.exr"),
                           ("single_view", "single_view_reflectance.exr", "single_view_sun.exr")):
            R_est, S_est = read_image(d / R), read_image(d / S)
            want = si_mse(R_est, tf.albedo, valid)
            worst["si_mse_rel"] = max(worst["si_mse_rel"], abs(row[meth]["reflectance_si_mse"] - want) / want)
            m = lit(S_est, cos, valid)
            iou = (m & truth_lit).sum() / (m | truth_lit).sum()
            worst["iou_abs"] = max(worst["iou_abs"], abs(row[meth]["sun_iou"] - iou))
    ratio = (np.median([r["method"]["reflectance_si_mse"] for r in res["views"]])
             / np.median([r["single_view"]["reflectance_si_mse"] for r in res["views"]]))
    worst["ratio_rel"] = abs(res["summary"]["reflectance_ratio"] - ratio) / ratio
    worst["views"] = len(res["views"])
    return worst


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("root", type=Path, help="a multiview benchmark folder `bench run --method rich-intrinsics` ran on")
    a = ap.parse_args(argv)
    bad = False
    for name in ("rich-intrinsics", "rich-intrinsics-noprobe"):
        if (a.root / "results" / name / "results.json").is_file():
            w = check(a.root, name)
            print(f"{name}: {w['views']} views; largest differences: si-MSE {w['si_mse_rel']:.1e} (relative), "
                  f"IoU {w['iou_abs']:.1e}, the summary's ratio {w['ratio_rel']:.1e}")
            bad |= w["si_mse_rel"] > 1e-5 or w["iou_abs"] > 1e-9 or w["ratio_rel"] > 1e-9
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
