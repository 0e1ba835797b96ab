"""The reflectance's colour of `sunlit intrinsics` (issue 29 item 4) on `sunlit bench make --kind
multiview` cases, against the true reflectance: without a probe or the sun's direction (``--sky perez
--sun auto``, no ``--sun-irradiance``: the real captures' case), per case

- ``today``: ``--white-balance none`` (the fitted sky's colour, the sun measured on the ground points in
  sun and in shadow: what `sunlit intrinsics` did before);
- ``daylight``: the default white balance (the light on the sunlit ground made neutral);
- ``gray_world``: ``today``'s reflectance scaled per channel so that its mean over the view is neutral
  (a common alternative, computed here only);
- ``gray_card``: ``--gray-card`` with an 18% card painted into view_00's photo where the truth has open
  ground in the sun and in shadow (its pixels ``0.18 x`` the true shading: the photo of a Lambertian card
  lying there) - the appendix's calibration;

and the exposure check: ``exposure``: the middle view photographed 1.5x brighter (clipped), found and
normalised; ``exposure_off``: the same without the normalisation.

Scores over the pixels with true geometry: the mean per-pixel angle between the reflectance's RGB and the
truth's (degrees), the angle between their mean colours (the cast, degrees), the per-channel scale the
si-MSE cannot absorb (the least-squares scale per channel over their mean, max |a_c - 1|), the
reflectance's si-MSE. The SfM model of the first run is reused (``--colmap``) by the others.

Fills docs/benchmarks.md, "The reflectance's colour: gray card, default white balance, exposure check
(issue 29 item 4; 2026-12-24)":

    .venv/bin/python experiments/multiview_colour.py /tmp/colour_mv --json /tmp/colour_mv.json

``--layers DIR ...`` instead reads layers folders of a real capture (`sunlit intrinsics
experiments/data/saranta_kolones --sky perez --sun auto ... -o DIR`, before and after) and prints the
reflectance's mean chromaticity over the ground and the walls (the proxy's normals) beside the photo's -
there is no truth there, only the cast:

    .venv/bin/python experiments/multiview_colour.py --layers before/ after/
"""
from __future__ import annotations

import dataclasses
import json
import shutil
import tempfile
import warnings
from pathlib import Path

import harness
import numpy as np

from sunlit.bench.metrics import si_mse
from sunlit.errors import SunlitError
from sunlit.estimation.reconstruction import write_colmap_model
from sunlit.io.images import read_image, write_image
from sunlit.io.scene_folder import load_scene_folder
from sunlit.lighting.multiview import colour
from sunlit.pipelines.rich_intrinsics import IntrinsicsRequest, run_method

RHO = 0.18
BOX = 8          # the painted card's side (pixels of a 200 px view)
VARIANTS = ("today", "daylight", "gray_card", "gray_card_probe", "exposure")


def colour_scores(R, T, valid) -> dict:
    p, g = np.asarray(R, np.float64)[valid], np.asarray(T, np.float64)[valid]
    ok = (np.linalg.norm(p, axis=1) > 1e-6) & (np.linalg.norm(g, axis=1) > 1e-6)
    cosang = np.sum(p[ok] * g[ok], 1) / (np.linalg.norm(p[ok], axis=1) * np.linalg.norm(g[ok], axis=1))
    mp, mg = p.mean(0), g.mean(0)
    a = (p * g).sum(0) / np.maximum((p * p).sum(0), 1e-12)
    return {"angle_deg": float(np.degrees(np.arccos(np.clip(cosang, -1, 1))).mean()),
            "cast_deg": float(np.degrees(np.arccos(np.clip(mp @ mg / np.linalg.norm(mp) / np.linalg.norm(mg),
                                                           -1, 1)))),
            "channel_scale": float(np.max(np.abs(a / a.mean() - 1))), "si_mse": si_mse(R, T, valid),
            "mean_rgb": (mp / mp.mean()).tolist(), "true_mean_rgb": (mg / mg.mean()).tolist()}


def card_boxes(truth, up_cam, E_true):
    """Boxes of BOX x BOX pixels in a view's truth (x0, y0, x1, y1): open ground in the sun and a surface in
    shadow that still sees some light (the benchmark's shadows fall mostly on its walls), each the nearest
    to the image's lower middle; None where either has no room."""
    import cv2
    geo = truth.depth > 0
    cos = np.clip(truth.normal @ np.asarray(truth.lighting["sun_direction"]), 0, None)
    sun = geo & (truth.normal @ up_cam > 0.97) & (truth.shading_sun.mean(2) > 0.9 * E_true.mean() * cos / np.pi)
    shade = geo & (truth.shading_sun.mean(2) < 0.01 * E_true.mean() / np.pi) & (truth.shading.mean(2) > 0.02)
    H, W = geo.shape
    out = []
    for m in (sun, shade):
        ok = cv2.erode(m.astype(np.uint8), np.ones((BOX + 4, BOX + 4), np.uint8)) > 0
        ys, xs = np.nonzero(ok)
        if not len(ys):
            return None
        k = np.argmin((xs - W / 2) ** 2 + (ys - 0.7 * H) ** 2)
        out.append((int(xs[k]) - BOX // 2, int(ys[k]) - BOX // 2, int(xs[k]) + BOX // 2, int(ys[k]) + BOX // 2))
    return out


def evaluate_case(case: Path, work: Path, variants=VARIANTS) -> list:
    cams = json.loads((case / "cameras.json").read_text())["views"]
    names = [c["name"] for c in cams]
    score = [names[0], names[len(names) // 2], names[-1]]
    info = json.loads((case / "case.json").read_text())
    E_true = np.asarray(info["sun_irradiance_rgb"])
    truth = {n: load_scene_folder(case / "truth" / Path(n).stem) for n in score}
    base = IntrinsicsRequest(photos=case / "photos", output=Path("/nonexistent"), sky="perez", sun="auto",
                             views=tuple(score), rays=32, progress=False)
    runs, failed, model = {}, {}, work / case.name / "sparse"

    def run(label, req):
        t = harness.Stopwatch()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                st = run_method(req, None if req.envmap is None else read_image(req.envmap), t)
            except SunlitError as exc:             # refused: recorded, not scored
                failed[label] = str(exc)
                return None
        runs[label] = (st, [str(w.message) for w in caught])
        return st

    if not (model / "cameras.bin").is_file():
        st = run("today", dataclasses.replace(base, white_balance="none"))
        write_colmap_model(st.rec, model)
    base = dataclasses.replace(base, colmap=model)
    if "today" in variants and "today" not in runs:
        run("today", dataclasses.replace(base, white_balance="none"))
    if "daylight" in variants:
        run("daylight", base)
    # the card painted into the last view of the arc with room for both boxes: 0.18 x the true shading
    # there, as photographed (8-bit sRGB)
    best = None
    for c in cams[::-1]:
        tk = load_scene_folder(case / "truth" / Path(c["name"]).stem)
        boxes = card_boxes(tk, np.asarray(c["world_to_camera"])[:3, :3] @ [0, 0, 1.0], E_true)
        if boxes is not None:
            best = (c["name"], tk, boxes)
            break
    if best is not None and {"gray_card", "gray_card_probe"} & set(variants):
        name, tk, boxes = best
        photos = work / case.name / "card_photos"
        shutil.copytree(case / "photos", photos, dirs_exist_ok=True)
        img = read_image(photos / name)
        for x0, y0, x1, y1 in boxes:
            img[y0:y1, x0:x1] = RHO * tk.shading[y0:y1, x0:x1]
        write_image(photos / name, np.clip(img, 0, 1))
        card = f"{name}:{','.join(map(str, boxes[0]))}:{','.join(map(str, boxes[1]))}"
        if "gray_card" in variants:
            run("gray_card", dataclasses.replace(base, photos=photos, gray_card=card))
        if "gray_card_probe" in variants:         # the card calibrating the case's probe (true K = 1)
            run("gray_card_probe", dataclasses.replace(base, photos=photos, gray_card=card, sky=None,
                                                       envmap=case / "probe.exr"))
    if "exposure" in variants:
        photos = work / case.name / "exposure_photos"
        shutil.copytree(case / "photos", photos, dirs_exist_ok=True)
        mid = names[len(names) // 2]
        write_image(photos / mid, np.clip(read_image(case / "photos" / mid) * 1.5, 0, 1))
        run("exposure", dataclasses.replace(base, photos=photos))
        tol = colour.EXPOSURE_TOLERANCE
        colour.EXPOSURE_TOLERANCE = 1e9                 # the same without the normalisation
        try:
            run("exposure_off", dataclasses.replace(base, photos=photos))
        finally:
            colour.EXPOSURE_TOLERANCE = tol
    rows = []
    for n in score:
        tf = truth[n]
        valid = tf.depth > 0
        row = {"case": case.name, "view": n, "scaled_view": names[len(names) // 2]}
        for label, (st, warned) in runs.items():
            R = st.results[n][1]["reflectance"]
            row[label] = colour_scores(R, tf.albedo, valid)
            row[label]["E_over_true"] = (np.asarray(st.sun_irradiance) / E_true).tolist()
            row[label]["white_balance"] = st.colour.get("white_balance")
            row[label]["warnings"] = warned
            if label.startswith("exposure"):
                row[label]["gains"] = st.colour["exposure"]["gains"]
        if "today" in runs:
            R = runs["today"][0].results[n][1]["reflectance"]
            m = R[valid].mean(0)
            row["gray_world"] = colour_scores(R * (m.mean() / m), tf.albedo, valid)
            row["gains_equal_exposures"] = runs["today"][0].colour["exposure"]["gains"]
        for k in ("gray_card", "gray_card_probe"):
            if k in runs:
                row[k]["card"] = runs[k][0].colour["gray_card"]
        row["failed"] = failed
        rows.append(row)
    return rows


def report(rows) -> str:
    lines = []
    say = lines.append
    labels = [k for k in ("today", "daylight", "gray_world", "gray_card", "gray_card_probe", "exposure", "exposure_off")
              if any(k in r for r in rows)]
    say(f"{len({r['case'] for r in rows})} cases, {len(rows)} views; medians over the views (the exposure rows: "
        "the 1.5x view only)")
    say(f"{'':<14}{'angle deg':>10}{'cast deg':>10}{'channel':>9}{'si-MSE':>10}   E / true (R,G,B)")
    for k in labels:
        rs = [r for r in rows if k in r and (not k.startswith("exposure") or r["view"] == _mid(r))]
        v = [r[k] for r in rs]
        E = np.median([x.get("E_over_true", [np.nan] * 3) for x in v], axis=0)
        say(f"{k:<14}{np.median([x['angle_deg'] for x in v]):>10.2f}{np.median([x['cast_deg'] for x in v]):>10.2f}"
            f"{np.median([x['channel_scale'] for x in v]):>9.3f}{np.median([x['si_mse'] for x in v]):>10.5f}   "
            + ", ".join(f"{e:.3f}" for e in E))
    g = np.array([list(r["gains_equal_exposures"].values()) for r in rows[::3] if "gains_equal_exposures" in r])
    if len(g):
        say(f"equal exposures: the gains found, max |g - 1| = {np.max(np.abs(g - 1)):.4f}")
    for r in rows[::3]:
        if "exposure" in r:
            gm = r["exposure"]["gains"][_mid(r)]
            others = max(abs(x - 1) for n, g in r["exposure"]["gains"].items() if n != _mid(r) for x in g)
            say(f"{r['case']}: {_mid(r)} photographed 1.5x: found {', '.join(f'{x:.3f}' for x in gm)}; "
                f"others max |g - 1| {others:.4f}")
    for r in rows[::3]:
        for k, why in r["failed"].items():
            say(f"{r['case']}: {k} refused: {why}")
    for r in rows[::3]:
        for k in [k for k in ("gray_card", "gray_card_probe") if k in r]:
            c = r[k]["card"]
            say(f"{r['case']}: {k} in {c['sun_view']}, sun {c['sun_box']} shadow {c['shadow_box']}: K "
                f"{np.round(c['environment_gain'], 3)}, E {np.round(c['sun_irradiance'], 3)}")
        if "daylight" in r:
            say(f"{r['case']}: daylight gains {r['daylight']['white_balance']}")
    return "\n".join(lines)


def _mid(row) -> str:
    return row["scaled_view"]


def layers_chromaticity(layers: Path) -> dict:
    """A layers folder of a real capture (no truth): per view, the reflectance's mean chromaticity (r, g, b
    over their sum) over the ground and the walls (the proxy's normals: within 25 degrees of up; within
    20 degrees of horizontal), the photo's over the same pixels, and the record's colour steps."""
    rec = json.loads((layers / "record.json").read_text())
    up = np.asarray(rec["up_world"])
    out = {"sun_irradiance": rec["sun_irradiance"], "white_balance": rec.get("white_balance"),
           "exposure": (rec.get("exposure") or {}).get("gains")}
    for n, v in rec["views"].items():
        d = layers / v["folder"]
        cam = json.loads((d / "camera.json").read_text())
        c = read_image(d / "normal.exr") @ (np.asarray(cam["world_to_camera"])[:3, :3] @ up)
        geo = read_image(d / "depth.exr")[..., 0] > 0
        R, I = read_image(d / "reflectance.exr"), read_image(d / "image.exr")
        for part, m in (("ground", geo & (c > np.cos(np.radians(25)))),
                        ("walls", geo & (np.abs(c) < np.sin(np.radians(20))))):
            r, i = R[m].mean(0), I[m].mean(0)
            out[f"{n} {part}"] = {"pixels": int(m.sum()), "reflectance": (r / r.sum()).round(4).tolist(),
                                  "photo": (i / i.sum()).round(4).tolist(), "reflectance_mean": float(r.mean())}
    return out


def build_parser():
    ap = harness.parser(__doc__, json=True, out=True)
    ap.add_argument("bench", type=Path, nargs="?", metavar="BENCH", help="a `bench make --kind multiview` folder")
    ap.add_argument("--layers", type=Path, nargs="+", metavar="DIR",
                    help="layers folders of a real capture instead (no truth)")
    ap.add_argument("--variants", default=",".join(VARIANTS), help="which runs (default: all): "
                    + ", ".join(VARIANTS))
    ap.add_argument("--work", type=Path, help="the folder for the runs' models and photos (default: a new "
                    "temporary one; a case's model there is reused)")
    return ap


def main(argv=None):
    a = build_parser().parse_args(argv)
    if a.layers:
        res = {str(d): layers_chromaticity(d) for d in a.layers}
        text = "\n".join(f"{d}\n" + "\n".join(f"  {k}: {json.dumps(v)}" for k, v in r.items()) for d, r in res.items())
        harness.report(a, "multiview_colour_real", [res], text)
        return
    rows, work = [], a.work or Path(tempfile.mkdtemp(prefix="mv_colour_"))
    for case in harness.case_dirs(a.bench, "case.json"):
        rows += evaluate_case(case, work, tuple(a.variants.split(",")))
    harness.report(a, "multiview_colour", rows, report(rows))


if __name__ == "__main__":
    main()
