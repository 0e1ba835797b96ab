"""The multi-view rich intrinsics (issue 13) on `sunlit bench make --kind multiview` cases, against the
true layers, with the paper's two baselines.

Per case: `sunlit intrinsics`'s steps (``run_method``) on the case's photos alone (COLMAP cameras, the
case's probe and sun direction - the paper's calibration - and the sun's irradiance given, as the
paper's gray card gives it); scored on three views (first, middle, last):

- (a) this method: the four layers of §7; also (a') the same without §6 (the points' sun visibility
  from the proxy's shadow rays alone, the same reconstruction);
- (b) the single-view baseline: ``sunlit decompose``'s sun-matte decomposition of the view, given its
  true normals for the surfaces (stronger than from the photo alone); it has a sun / environment split
  but no sky / indirect split;
- (c) the proxy-only baseline (the paper's Fig. 11): every pixel's proxy point lit by §5 (the proxy's
  shadow ray for the sun), ``R = I / S``; pixels the proxy misses are holes (their share is reported)
  and left out of (c)'s scores.

Scores over the pixels with true geometry: scale-invariant MSE and LMSE of each layer (reflectance,
total illumination, sun, sky, indirect); the sun and sky layers in the truly sunlit pixels (and the sky
in the shadowed ones): median relative error and colour angle (``layer_errors``, §7.2's separation;
docs/benchmarks.md "§7.2's sun / sky separation"); the sun visibility's IoU per pixel (lit: the sun layer over its
own scale times the true cosine above 0.5; truth: shading_sun over E cos / pi above 0.5, where cos > 0.1)
and at the points the view sees. Also: registered views, points per view, the sun's irradiance measured
without the gray card (``sun_irradiance_from_points``) against the truth, the time of each step.

``--sky-fit`` also runs each case without the probe and the sun's direction (``--sky perez --sun
auto``): the sun from the views' shadows and the proxy (its error against the true direction), a
Perez sky fitted to the views' sky pixels, and the layers from those ("method_sky_fit"). The
benchmark's sky is a Perez sky too: for the sky fit this is the best case.

The harness's ``sunlit bench run DIR --method rich-intrinsics [--no-probe]`` (sunlit.bench.multiview_run)
scores the same reflectance si-MSE and sun IoU (the lit rule shared: ``lit_mask``) with results.json and the
layers kept; this script adds the LMSE, (a') and (c), the points' IoU and the irradiance without the card.

Fills docs/benchmarks.md, section "Multi-view rich intrinsics (issue 13; 2026-12-22)" (its layer
table, the sky fit, the times):

    .venv/bin/python experiments/multiview_eval.py bench_out/multiview400 [--sky-fit] [--json out.json]

Prints the table; ``--json FILE`` the per-view rows; ``--out DIR`` multiview_eval.md / .json.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import harness
import numpy as np

from sunlit.bench.metrics import lmse, si_mse
from sunlit.bench.multiview_run import iou, lit_mask
from sunlit.io.images import read_image
from sunlit.io.scene_folder import load_scene_folder
from sunlit.lighting.decomposition import decompose
from sunlit.lighting.multiview.illumination import illumination_at_points, point_radiance, sun_irradiance_from_points
from sunlit.pipelines.rich_intrinsics import IntrinsicsRequest, layers_for_view, run_method

LAYERS = ("reflectance", "total", "sun", "sky", "indirect")


def scores(est: dict, truth: dict, mask) -> dict:
    out = {}
    for k in LAYERS:
        if est.get(k) is not None:
            out[f"{k}_si_mse"] = si_mse(est[k], truth[k], mask)
            out[f"{k}_lmse"] = lmse(est[k], truth[k], mask)
    return out


def layer_errors(est: dict, truth: dict, lit, shade) -> dict:
    """The sun and sky layers against the truth in the sunlit pixels (and the sky in the shadowed ones):
    the median relative error per pixel ``|est - truth| / |truth|`` (absolute: the method is given the
    sun's irradiance) and the median angle between the estimated and the true RGB (degrees; the colour
    alone, which the total's chromaticity gets wrong)."""
    out = {}
    for k, m, tag in (("sun", lit, "lit"), ("sky", lit, "lit"), ("sky", shade, "shadow")):
        e, t = np.asarray(est[k], np.float64)[m], np.asarray(truth[k], np.float64)[m]
        nt, ne = np.linalg.norm(t, axis=-1), np.linalg.norm(e, axis=-1)
        ok = nt > 1e-6
        out[f"{k}_rel_{tag}"] = float(np.median(np.linalg.norm(e - t, axis=-1)[ok] / nt[ok])) if ok.any() else np.nan
        c = (e * t).sum(-1)[ok] / np.maximum(ne[ok] * nt[ok], 1e-12)
        out[f"{k}_deg_{tag}"] = float(np.degrees(np.median(np.arccos(np.clip(c, -1, 1))))) if ok.any() else np.nan
    return out


def proxy_only(st, view, depth, normal):
    """(c): §5 at each pixel's proxy point (world), ``R = I / S``; None where the proxy is missed."""
    V, F = st.proxy
    M = view.world_to_camera
    R, t = M[:3, :3], M[:3, 3]
    hit = depth > 0
    X = view.camera.unproject(view.camera.pixel_grid()[hit], depth[hit])
    Pw, Nw = (X - t) @ R, normal[hit] @ R
    ill = illumination_at_points(Pw, Nw, V, F, st.vertex_radiance, st.env_world, st.up, st.sun_world,
                                 st.sun_irradiance, n_rays=32)
    H, W = depth.shape
    lay = {k: np.zeros((H, W, 3), np.float32) for k in ("sun", "sky", "indirect")}
    lay["sun"][hit] = ill.v_sun_init[:, None] * ill.sun_hat
    lay["sky"][hit], lay["indirect"][hit] = ill.sky, ill.indirect
    lay["total"] = lay["sun"] + lay["sky"] + lay["indirect"]
    lay["reflectance"] = np.where(hit[..., None], view.image / np.maximum(lay["total"], 1e-6), 0).astype(np.float32)
    return lay, hit


def evaluate_case(case: Path, sky_fit: bool = False) -> list:
    cams = json.loads((case / "cameras.json").read_text())["views"]
    names = [c["name"] for c in cams]
    score_views = [names[0], names[len(names) // 2], names[-1]]
    t0 = load_scene_folder(case / "truth" / Path(names[0]).stem)
    req = IntrinsicsRequest(photos=case / "photos", output=Path("/nonexistent"), envmap=case / "probe.exr",
                            sun_dir=tuple(t0.lighting["sun_direction"]), views=tuple(score_views),
                            sun_irradiance=tuple(t0.lighting["sun_irradiance"]), progress=False)
    stage = harness.Stopwatch()
    times = stage.times
    st = run_method(req, read_image(case / "probe.exr"), stage)
    rec = st.rec
    I_pts = point_radiance(rec.points, rec.visibility, rec.views)
    E_auto = sun_irradiance_from_points(I_pts, st.illum, st.keep, st.normals, st.up, st.sun_world)
    E_true = np.asarray(t0.lighting["sun_irradiance"])
    rows = []
    for n in score_views:
        view, layers, depth, nrm, n_px = st.results[n]
        tf = load_scene_folder(case / "truth" / Path(n).stem)
        truth = {"reflectance": tf.albedo, "total": tf.shading, "sun": tf.shading_sun,
                 "sky": read_image(case / "truth" / Path(n).stem / "sky.exr"),
                 "indirect": read_image(case / "truth" / Path(n).stem / "indirect.exr")}
        valid = tf.depth > 0
        l_cam = np.asarray(tf.lighting["sun_direction"])
        cos = np.clip(tf.normal @ l_cam, 0, None)
        lit_true = valid & (cos > 0.1) & (tf.shading_sun.mean(axis=2) > 0.5 * E_true.mean() * cos / np.pi)
        j = rec.view(n)
        row = {"case": case.name, "view": n, "registered": len(rec.views), "points": int(len(rec.points)),
               "points_seen": int(rec.visibility[:, j].sum()), "constrained_pixels": n_px,
               "E_auto_over_true": float(E_auto.mean() / E_true.mean()), "times": times}
        # (a)
        row["method"] = scores(layers, truth, valid)
        row["method"]["sun_iou_pixels"] = iou(lit_mask(layers["sun"], cos, valid), lit_true)
        shade = valid & ~lit_true
        row["method"].update(layer_errors(layers, truth, lit_true, shade))
        vis = rec.visibility[:, j]
        Xc = rec.points[vis] @ view.world_to_camera[:3, :3].T + view.world_to_camera[:3, 3]
        q = view.camera.project(Xc)
        ok = (Xc[:, 2] > 0) & (q[:, 0] >= 0) & (q[:, 0] < view.camera.width) & (q[:, 1] >= 0) \
            & (q[:, 1] < view.camera.height)
        qi = np.floor(q[ok]).astype(int)
        on = valid[qi[:, 1], qi[:, 0]] & (cos[qi[:, 1], qi[:, 0]] > 0.1)
        v_all = st.illum.v_sun_init if st.visibility is None else st.visibility.v_sun
        v_pts = v_all[vis][ok][on] > 0.5
        v_true = lit_true[qi[:, 1], qi[:, 0]][on]
        row["method"]["sun_iou_points_proxy_rays"] = iou(st.illum.v_sun_init[vis][ok][on] > 0.5, v_true)
        row["method"]["sun_iou_points"] = iou(v_pts, v_true)
        # (a'): the same reconstruction and §5, the proxy's shadow rays for the visibility
        il = st.illum
        sun0 = il.v_sun_init[:, None] * il.sun_hat
        lay0, _ = layers_for_view(view, rec, sun0 + il.sky + il.indirect, sun0, il.sky, il.indirect, st.keep)
        row["method_no_s6"] = scores(lay0, truth, valid)
        row["method_no_s6"]["sun_iou_pixels"] = iou(lit_mask(lay0["sun"], cos, valid), lit_true)
        row["method_no_s6"]["sun_iou_points"] = row["method"]["sun_iou_points_proxy_rays"]
        row["method_no_s6"].update(layer_errors(lay0, truth, lit_true, shade))
        # (a) without §7.2's shadow-boundary inpainting (layers_for_view given no normals)
        used = st.keep if st.visibility is None else st.keep & st.visibility.used
        sun1 = v_all[:, None] * il.sun_hat
        lay1, _ = layers_for_view(view, rec, sun1 + il.sky + il.indirect, sun1, il.sky, il.indirect, used)
        row["method_no_inpaint"] = scores(lay1, truth, valid)
        row["method_no_inpaint"]["sun_iou_pixels"] = iou(lit_mask(lay1["sun"], cos, valid), lit_true)
        row["method_no_inpaint"].update(layer_errors(lay1, truth, lit_true, shade))
        # (b)
        dec = decompose(view.image, "sun_matte", normal=tf.normal)
        sv = {"reflectance": dec.albedo, "total": dec.shading, "sun": dec.shading_sun}
        row["single_view"] = scores(sv, truth, valid)
        row["single_view"]["sun_iou_pixels"] = iou(lit_mask(dec.shading_sun, cos, valid), lit_true)
        # (c)
        px, hit = proxy_only(st, view, depth, nrm)
        m = valid & hit
        row["proxy_only"] = scores(px, truth, m)
        row["proxy_only"]["sun_iou_pixels"] = iou(lit_mask(px["sun"], cos, m), lit_true & m)
        row["proxy_only"]["holes"] = float(1 - m.sum() / max(valid.sum(), 1))
        row["proxy_only"].update(layer_errors(px, truth, lit_true & m, shade & m))
        rows.append(row)
    if sky_fit:
        # no probe, no sun direction: the sun from the views' shadows, a Perez sky fitted to their sky
        req2 = dataclasses.replace(req, envmap=None, sun_dir=None)
        st2 = run_method(req2, None)
        # the true direction (view_00's camera space, the reference view) in this run's SfM world
        sun_true = st2.ref.world_to_camera[:3, :3].T @ np.asarray(t0.lighting["sun_direction"])
        err = float(np.degrees(np.arccos(np.clip(st2.sun_world @ sun_true, -1, 1))))
        for row in rows:
            view, layers, _, _, _ = st2.results[row["view"]]
            tf = load_scene_folder(case / "truth" / Path(row["view"]).stem)
            truth = {"reflectance": tf.albedo, "total": tf.shading, "sun": tf.shading_sun,
                     "sky": read_image(case / "truth" / Path(row["view"]).stem / "sky.exr"),
                     "indirect": read_image(case / "truth" / Path(row["view"]).stem / "indirect.exr")}
            cos = np.clip(tf.normal @ np.asarray(tf.lighting["sun_direction"]), 0, None)
            valid = tf.depth > 0
            lit_true = valid & (cos > 0.1) & (tf.shading_sun.mean(axis=2) > 0.5 * E_true.mean() * cos / np.pi)
            row["method_sky_fit"] = scores(layers, truth, valid)
            row["method_sky_fit"]["sun_iou_pixels"] = iou(lit_mask(layers["sun"], cos, valid), lit_true)
            row["method_sky_fit"].update(layer_errors(layers, truth, lit_true, valid & ~lit_true))
            row["sky_fit"] = {"sun_error_deg": err, "turbidity": st2.sky.turbidity, "rel_rms": st2.sky.rel_rms,
                              "pixels": st2.sky.pixels, "turbidity_true": json.loads(
                                  (case / "case.json").read_text())["sky"]["turbidity"],
                              "sun_z": st2.sun_estimate.score}
    return rows


def report(rows) -> str:
    """The table over the views scored, the sky fit, the holes, the irradiance without the gray card and
    the times, as printed."""
    lines = []
    say = lines.append
    say(f"{len({r['case'] for r in rows})} cases, {len(rows)} views scored; registered "
        f"{sorted({r['registered'] for r in rows})} of 12; points {np.median([r['points'] for r in rows]):.0f} "
        f"(median), seen per view {np.median([r['points_seen'] for r in rows]):.0f}, constrained pixels "
        f"{np.median([r['constrained_pixels'] for r in rows]):.0f}")
    say(f"{'':<18}" + "".join(f"{k + ' si-MSE':>20}{'LMSE':>8}" for k in LAYERS)
        + f"{'sun IoU px':>12}{'at points':>10}")
    for meth in ("method", "method_no_inpaint", "method_no_s6", "method_sky_fit", "single_view", "proxy_only"):
        if meth not in rows[0]:
            continue
        line = f"{meth:<18}"
        for k in LAYERS:
            v = [r[meth].get(f"{k}_si_mse") for r in rows]
            w = [r[meth].get(f"{k}_lmse") for r in rows]
            line += (f"{np.median(v):>20.5f}{np.median(w):>8.3f}" if v[0] is not None else f"{'-':>20}{'-':>8}")
        line += f"{np.median([r[meth]['sun_iou_pixels'] for r in rows]):>12.3f}"
        line += f"{np.median([r[meth].get('sun_iou_points', np.nan) for r in rows]):>10.3f}"
        say(line)
    say("the sun and sky layers against the truth (median over the views of the per-pixel medians): relative "
        "error | colour angle")
    say(f"{'':<18}{'sun, sunlit':>22}{'sky, sunlit':>22}{'sky, shadow':>22}")
    for meth in ("method", "method_no_inpaint", "method_no_s6", "method_sky_fit", "proxy_only"):
        if meth not in rows[0]:
            continue
        say(f"{meth:<18}" + "".join(
            f"{np.median([r[meth][f'{k}_rel_{t}'] for r in rows]):>12.3f} | "
            f"{np.median([r[meth][f'{k}_deg_{t}'] for r in rows]):>5.2f}°"
            for k, t in (("sun", "lit"), ("sky", "lit"), ("sky", "shadow"))))
    if "sky_fit" in rows[0]:
        e = [r["sky_fit"]["sun_error_deg"] for r in rows[::3]]
        say(f"no probe (--sky perez --sun auto): the sun from the shadows, error median {np.median(e):.2f} deg "
            f"(per case {[round(x, 2) for x in e]}); turbidity fitted / true "
            f"{[(round(r['sky_fit']['turbidity'], 2), round(r['sky_fit']['turbidity_true'], 2)) for r in rows[::3]]}"
            f", sky samples "
            f"{np.median([r['sky_fit']['pixels'] for r in rows]):.0f}")
    say(f"proxy-only holes (median share of the pixels): {np.median([r['proxy_only']['holes'] for r in rows]):.3f}")
    say(f"sun irradiance without the gray card / true: {sorted({round(r['E_auto_over_true'], 3) for r in rows})}")
    t = rows[0]["times"]
    keys = list(t)
    say("seconds (median over cases): " + ", ".join(
        f"{k} {np.median([r['times'][k] for r in rows if k in r['times']]):.1f}" for k in keys))
    return "\n".join(lines)


def build_parser():
    ap = harness.parser(__doc__, bench=True, json=True, out=True)
    ap.add_argument("--sky-fit", action="store_true",
                    help="also run without the probe and the sun's direction (--sky perez --sun auto)")
    return ap


def main(argv=None):
    a = build_parser().parse_args(argv)
    rows = []
    for case in harness.case_dirs(a.bench, "case.json"):
        rows += evaluate_case(case, sky_fit=a.sky_fit)
    harness.report(a, "multiview_eval", rows, report(rows))


if __name__ == "__main__":
    main()
