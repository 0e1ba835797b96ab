"""``sunlit bench run DIR --method rich-intrinsics``: the multi-view rich intrinsics (issue 13) on
``bench make --kind multiview`` cases, scored against the true layers (issue 29 item 6).

Per case the method (:func:`sunlit.pipelines.rich_intrinsics.run_method`) gets the photos alone, with the
case's probe, the sun's direction and irradiance (the paper's calibration: probe and gray card) - or,
``probe=False``, the sun's irradiance alone (``--sky perez --sun auto``: the sun from the views' shadows,
a Perez sky fitted to the views' sky). Three views are scored (first, middle, last), over the pixels with
true geometry:

- ``reflectance_si_mse`` (and the sun, sky, indirect and total layers'): the scale-invariant MSE
  (:func:`sunlit.bench.metrics.si_mse`) of the method's layer against the truth; ``single_view``: the
  same for ``sunlit decompose``'s sun-matte decomposition of the view alone, given its true normals
  (the baseline the target's ratio is against);
- ``sun_iou``: the IoU of the pixels each calls lit - the estimate's sun layer over its own scale times
  the true cosine above 0.5 (:func:`lit_mask`) against the truth's ``shading_sun > 0.5 E cos / pi``
  (:func:`true_lit`), where ``cos > 0.1``. The truth is rendered with every caster, so the shadows of
  casters the proxy lacks (``--profile foliage``) count;
- with ``--profile foliage`` cases, ``proxy_bound_sun_iou``: the same IoU for the sun rendered with the
  casters a proxy can hold alone (``shading_sun_proxy.exr``): the best a visibility from the proxy's
  shadow rays alone can do; ``missing_shadow_share``: the share of the truly shadowed pixels lit there;
- ``points``: the same lit/shadow call at the reconstructed points, before §7 spreads them over the
  pixels (:func:`point_sun_scores`): the IoU of the proxy's shadow rays (``v_sun_init``) and of §6's
  visibility against the truth at each point, and the share of the points in shadows of casters the
  proxy lacks that §6 puts in shadow - which tells a loss of §6 from one of the propagation.

``results/rich-intrinsics[-noprobe]/``: ``results.json`` (summary and one row per scored view),
``results.md``, and ``layers/CASE/VIEW/`` the layers scored (``reflectance.exr``, ``sun.exr``,
``sky.exr``, ``indirect.exr``, ``total.exr``, ``single_view_reflectance.exr``, ``single_view_sun.exr``)
from which every number can be recomputed.
"""
from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import numpy as np

from sunlit.bench.metrics import si_mse
from sunlit.errors import InputFileError
from sunlit.io.atomic import atomic_write_json, atomic_write_text
from sunlit.io.images import read_image, write_exr

log = logging.getLogger(__name__)

LAYERS = ("reflectance", "total", "sun", "sky", "indirect")
TARGET_RATIO, TARGET_IOU = 0.5, 0.9      # issue 29: si-MSE <= 0.5 x the single view's, IoU >= 0.9


def lit_mask(S_sun, cos, valid):
    """Pixels an estimate calls lit: its sun layer over its own scale times the true cosine above 0.5.
    The scale is the median of ``S_sun / cos`` over the pixels above a fifth of its 99th percentile."""
    ratio = np.where(cos > 0.1, S_sun.mean(axis=2) / np.maximum(cos, 1e-3), 0.0)
    ref = ratio[valid & (cos > 0.1)]
    if ref.size == 0 or ref.max() <= 0:
        return np.zeros_like(valid)
    k = np.median(ref[ref > 0.2 * np.percentile(ref, 99)])
    return valid & (cos > 0.1) & (ratio > 0.5 * k)


def true_lit(shading_sun, cos, valid, E_mean: float):
    """The truly lit pixels: ``shading_sun > 0.5 E cos / pi`` where ``cos > 0.1``."""
    return valid & (cos > 0.1) & (shading_sun.mean(axis=2) > 0.5 * E_mean * cos / np.pi)


def iou(a, b) -> float:
    u = (a | b).sum()
    return float((a & b).sum() / u) if u else float("nan")


def scores(est: dict, truth: dict, mask) -> dict:
    """Each layer's scale-invariant MSE over ``mask``."""
    return {f"{k}_si_mse": si_mse(est[k], truth[k], mask) for k in LAYERS if est.get(k) is not None}


def truth_of(case: Path, view: str) -> tuple:
    """(scene folder, true layers) of ``view`` (a photo's name)."""
    from sunlit.io.scene_folder import load_scene_folder
    d = case / "truth" / Path(view).stem
    tf = load_scene_folder(d)
    truth = {"reflectance": tf.albedo, "total": tf.shading, "sun": tf.shading_sun,
             "sky": read_image(d / "sky.exr"), "indirect": read_image(d / "indirect.exr")}
    return tf, truth


def multiview_cases(root: Path) -> list:
    """The ``bench make --kind multiview`` case folders of ``root``."""
    return sorted(p for p in Path(root).iterdir() if (p / "case.json").is_file() and (p / "cameras.json").is_file()
                  and json.loads((p / "case.json").read_text()).get("kind") == "multiview")


def _reconstruct_once(case: Path, model_dir: Path) -> list:
    """COLMAP on the case's photos once, its model kept in ``model_dir`` (``--colmap`` for the method's
    run): the names of the registered views, sorted."""
    from sunlit.estimation.reconstruction import photo_paths, structure_from_motion, write_colmap_model
    from sunlit.options import IntrinsicsRequest
    d = IntrinsicsRequest(photos=case / "photos", output=Path("/nonexistent"))
    rec = structure_from_motion(photo_paths(case / "photos"), read_image, max_size=d.max_size, threads=d.sfm_threads)
    write_colmap_model(rec, model_dir)
    return sorted(v.name for v in rec.views)


def points_truth(rec, per_view) -> tuple:
    """Each point's true lit/shadow from per-view truth images ``per_view`` (one ``(lit, facing, albedo)``
    of (H, W) arrays per registered view, in ``rec.views``' order): the majority of ``lit`` at its pixel
    (the pixel it falls in, the photos' size scaled to the truth's) over the views of its track where
    ``facing``, and the largest ``albedo`` seen. Returns (lit (N,) bool, seen (N,) counts, albedo (N,))."""
    N = len(rec.points)
    lit, seen, alb = np.zeros(N), np.zeros(N), np.zeros(N)
    for j, (view, (lt, facing, albedo)) in enumerate(zip(rec.views, per_view)):
        H, W = lt.shape
        sel = np.nonzero(rec.visibility[:, j])[0]
        Xc = rec.points[sel] @ view.world_to_camera[:3, :3].T + view.world_to_camera[:3, 3]
        q = view.camera.project(Xc)
        cols = np.floor(q[:, 0] * W / view.camera.width).astype(int)
        rows = np.floor(q[:, 1] * H / view.camera.height).astype(int)
        ok = (Xc[:, 2] > 0) & (cols >= 0) & (cols < W) & (rows >= 0) & (rows < H)
        sel, cols, rows = sel[ok], cols[ok], rows[ok]
        f = facing[rows, cols]
        lit[sel[f]] += lt[rows, cols][f]
        seen[sel[f]] += 1
        alb[sel] = np.maximum(alb[sel], albedo[rows, cols])
    return lit > 0.5 * seen, seen, alb


def point_sun_scores(st, case: Path, E_mean: float) -> dict:
    """§6 judged at the points (:func:`points_truth` with :func:`true_lit`, ``cos > 0.1``): points no view
    sees facing the sun, or whose true albedo is under 0.02 (sky, and the leaf cards, which have no
    albedo in the truth) are left out. Returns the IoUs of the lit points called by the proxy's shadow
    rays (``proxy_iou``) and by §6 (``iou``), the number of points scored, of points in shadows of casters
    the proxy lacks (the proxy calls them lit), and the share of those §6 puts in shadow (``unseen_moved``)."""
    per_view = []
    for view in st.rec.views:
        tf, truth = truth_of(case, view.name)
        cos = np.clip(tf.normal @ np.asarray(tf.lighting["sun_direction"]), 0, None)
        per_view.append((true_lit(tf.shading_sun, cos, tf.depth > 0, E_mean), cos > 0.1,
                         truth["reflectance"].mean(axis=2)))
    true, seen, alb = points_truth(st.rec, per_view)
    scored = np.asarray(st.keep, bool) & (seen > 0) & (alb > 0.02)
    v_init = np.asarray(st.illum.v_sun_init) > 0.5
    v_fin = v_init if st.visibility is None else np.asarray(st.visibility.v_sun) > 0.5
    unseen = scored & v_init & ~true
    return {"points": int(scored.sum()), "proxy_iou": iou(v_init & scored, true & scored),
            "iou": iou(v_fin & scored, true & scored), "unseen_caster_points": int(unseen.sum()),
            "unseen_moved": float((unseen & ~v_fin).sum() / max(unseen.sum(), 1))}


def score_case(case: Path, probe: bool, out_dir: Path) -> list:
    """Run the method on ``case`` and score three of its registered views (the first, middle and last);
    their layers go to ``out_dir/layers``. The reference view is the first registered: the probe (shot in
    view_00's camera space) is turned into its camera space by the true cameras, the sun's direction is
    its truth's."""
    import tempfile

    from sunlit.lighting.decomposition import decompose
    from sunlit.lighting.envmap.equirect import rotate_envmap
    from sunlit.options import IntrinsicsRequest
    from sunlit.pipelines.rich_intrinsics import run_method
    cams = json.loads((case / "cameras.json").read_text())["views"]
    W2C = {c["name"]: np.asarray(c["world_to_camera"], np.float64) for c in cams}
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="sunlit-mv-") as td:
        registered = _reconstruct_once(case, Path(td) / "sparse")
        if len(registered) < 2:
            raise InputFileError(f"{case.name}: only {len(registered)} view(s) registered")
        score_views = [registered[0], registered[len(registered) // 2], registered[-1]]
        ref = registered[0]
        tr, _ = truth_of(case, ref)
        E = np.asarray(tr.lighting["sun_irradiance"], np.float64)
        env = None
        if probe:
            env = read_image(case / "probe.exr")
            if ref != cams[0]["name"]:       # view_00's camera space -> the reference view's
                env = rotate_envmap(env, W2C[ref][:3, :3] @ W2C[cams[0]["name"]][:3, :3].T)
        req = IntrinsicsRequest(photos=case / "photos", output=Path("/nonexistent"),
                                envmap=case / "probe.exr" if probe else None,
                                sun_dir=tuple(tr.lighting["sun_direction"]) if probe else None,
                                views=tuple(dict.fromkeys(score_views)), sun_irradiance=tuple(E),
                                reference_view=ref, colmap=Path(td) / "sparse", progress=False)
        st = run_method(req, env)
    seconds = time.perf_counter() - t_start
    sun_err = None
    if not probe:       # the true direction (the reference view's camera space) in this run's SfM world
        sun_true = st.ref.world_to_camera[:3, :3].T @ np.asarray(tr.lighting["sun_direction"])
        sun_err = float(np.degrees(np.arccos(np.clip(st.sun_world @ sun_true, -1, 1))))
    pts = point_sun_scores(st, case, float(E.mean()))
    rows = []
    for n in score_views:
        view, layers, _, _, n_px = st.results[n]
        tf, truth = truth_of(case, n)
        valid = tf.depth > 0
        cos = np.clip(tf.normal @ np.asarray(tf.lighting["sun_direction"]), 0, None)
        lit_t = true_lit(tf.shading_sun, cos, valid, float(E.mean()))
        dec = decompose(view.image, "sun_matte", normal=tf.normal)
        single = {"reflectance": dec.albedo, "total": dec.shading, "sun": dec.shading_sun}
        row = {"case": case.name, "view": n, "registered": len(st.rec.views), "views": len(cams),
               "reference_view": ref, "points": int(len(st.rec.points)),
               "constrained_pixels": int(n_px), "seconds_case": seconds, "points_sun": pts,
               "method": {**scores(layers, truth, valid), "sun_iou": iou(lit_mask(layers["sun"], cos, valid), lit_t)},
               "single_view": {**scores(single, truth, valid),
                               "sun_iou": iou(lit_mask(dec.shading_sun, cos, valid), lit_t)}}
        row["reflectance_ratio"] = row["method"]["reflectance_si_mse"] / max(row["single_view"]["reflectance_si_mse"],
                                                                             1e-12)
        if sun_err is not None:
            row["sun_error_deg"] = sun_err
        proxy_file = case / "truth" / Path(n).stem / "shading_sun_proxy.exr"
        if proxy_file.is_file():
            lit_p = true_lit(read_image(proxy_file), cos, valid, float(E.mean()))
            shadow = valid & (cos > 0.1) & ~lit_t
            row["proxy_bound_sun_iou"] = iou(lit_p, lit_t)
            row["missing_shadow_share"] = float((shadow & lit_p).sum() / max(shadow.sum(), 1))
        d = out_dir / "layers" / case.name / Path(n).stem
        d.mkdir(parents=True, exist_ok=True)
        for k in LAYERS:
            write_exr(d / f"{k}.exr", np.asarray(layers[k], np.float32))
        write_exr(d / "single_view_reflectance.exr", np.asarray(dec.albedo, np.float32))
        write_exr(d / "single_view_sun.exr", np.asarray(dec.shading_sun, np.float32))
        rows.append(row)
    return rows


def summarise(rows: list) -> dict:
    """Medians over the scored views, and the issue's targets."""
    med = lambda xs: float(np.median(xs)) if len(xs) else float("nan")
    out = {"views_scored": len(rows), "cases": len({r["case"] for r in rows})}
    for meth in ("method", "single_view"):
        out[meth] = {k: med([r[meth][k] for r in rows if k in r[meth]]) for k in rows[0][meth]}
    out["reflectance_ratio"] = out["method"]["reflectance_si_mse"] / max(out["single_view"]["reflectance_si_mse"],
                                                                         1e-12)
    for k in ("proxy_bound_sun_iou", "missing_shadow_share", "sun_error_deg"):
        vals = [r[k] for r in rows if k in r]
        if vals:
            out[k] = med(vals)
    per_case = list({r["case"]: r["points_sun"] for r in rows if "points_sun" in r}.values())
    if per_case:
        out["points_sun"] = {k: med([p[k] for p in per_case]) for k in per_case[0]}
    out["targets"] = {"reflectance_ratio_max": TARGET_RATIO, "sun_iou_min": TARGET_IOU,
                      "reflectance_met": bool(out["reflectance_ratio"] <= TARGET_RATIO),
                      "sun_iou_met": bool(out["method"]["sun_iou"] >= TARGET_IOU)}
    return out


def _markdown(title: str, summary: dict, rows: list) -> str:
    f = lambda x, nd=5: "—" if x is None or not np.isfinite(x) else f"{x:.{nd}f}"
    md = [f"# {title} ({summary['cases']} cases, {summary['views_scored']} views scored)", "",
          "| | reflectance si-MSE | sun si-MSE | sky si-MSE | indirect si-MSE | sun IoU |", "|---|---|---|---|---|---|"]
    for meth in ("method", "single_view"):
        s = summary[meth]
        md.append(f"| {meth} | {f(s.get('reflectance_si_mse'))} | {f(s.get('sun_si_mse'))} | "
                  f"{f(s.get('sky_si_mse'))} | {f(s.get('indirect_si_mse'))} | {f(s.get('sun_iou'), 3)} |")
    t = summary["targets"]
    md += ["", f"reflectance si-MSE / the single view's: **{f(summary['reflectance_ratio'], 3)}** (target <= "
               f"{t['reflectance_ratio_max']}: {'met' if t['reflectance_met'] else 'missed'}); sun IoU "
               f"**{f(summary['method']['sun_iou'], 3)}** (target >= {t['sun_iou_min']}: "
               f"{'met' if t['sun_iou_met'] else 'missed'})"]
    if "proxy_bound_sun_iou" in summary:
        md.append(f"the sun with the proxy's casters alone: IoU {f(summary['proxy_bound_sun_iou'], 3)} against the "
                  f"truth; {f(100 * summary['missing_shadow_share'], 1)}% of the shadowed pixels are shadows of "
                  f"casters the proxy lacks")
    if "points_sun" in summary:
        p = summary["points_sun"]
        md.append(f"at the points, before §7 spreads them (median of {summary['cases']} cases): sun IoU "
                  f"{f(p['iou'], 3)} after §6, {f(p['proxy_iou'], 3)} from the proxy's shadow rays; §6 puts "
                  f"{f(100 * p['unseen_moved'], 1)}% of the points in shadows of casters the proxy lacks in shadow")
    if "sun_error_deg" in summary:
        md.append(f"the sun from the shadows (no probe): {f(summary['sun_error_deg'], 2)} deg median error")
    md += ["", "| case | view | registered | reflectance si-MSE | single view | ratio | sun IoU | proxy bound |",
           "|---|---|---|---|---|---|---|---|"]
    md += [f"| {r['case']} | {r['view']} | {r['registered']} | {f(r['method']['reflectance_si_mse'])} | "
           f"{f(r['single_view']['reflectance_si_mse'])} | {f(r['reflectance_ratio'], 3)} | "
           f"{f(r['method']['sun_iou'], 3)} | {f(r.get('proxy_bound_sun_iou'), 3)} |" for r in rows]
    return "\n".join(md) + "\n"


def run_multiview_benchmark(root, probe: bool = True, limit: int | None = None, progress: bool = True,
                            run: dict | None = None) -> dict:
    """Score the rich intrinsics on every multiview case of ``root`` (the module docstring); a case
    the method cannot run on (too few registered views) is reported in ``failed``."""
    from sunlit.errors import SunlitError
    root = Path(root)
    if not root.is_dir():
        raise InputFileError(f"{root}: not a benchmark folder")
    cases = multiview_cases(root)
    if not cases:
        raise InputFileError(f"{root}: no multiview cases (make some with `sunlit bench make --kind multiview`)")
    cases = cases[:limit] if limit else cases
    name = "rich-intrinsics" + ("" if probe else "-noprobe")
    out_dir = root / "results" / name
    out_dir.mkdir(parents=True, exist_ok=True)
    from tqdm import tqdm
    rows, failed, t0 = [], [], time.perf_counter()
    for case in tqdm(cases, desc=f"bench run {name}", unit="case", disable=not progress):
        try:
            rows += score_case(case, probe, out_dir)
        except SunlitError as exc:
            failed.append(f"{case.name}: {exc}")
            log.info("rich-intrinsics failed on %s: %s", case.name, exc)
    if not rows:
        raise InputFileError(f"{root}: no case could be scored with --method rich-intrinsics ({len(failed)} failed; "
                             f"the first: {failed[0] if failed else 'none'})")
    summary = {**summarise(rows), "probe": probe, "failed": failed, "wall_s": time.perf_counter() - t0}
    atomic_write_json(out_dir / "results.json", {"method": "rich-intrinsics", "probe": probe, "summary": summary,
                                                 "views": rows, **({"run": run} if run is not None else {})})
    title = "rich-intrinsics" + (", probe and sun given" if probe else ", no probe (--sky perez --sun auto)")
    atomic_write_text(out_dir / "results.md", _markdown(title, summary, rows))
    return {"results": str(out_dir), **summary}


__all__ = ["iou", "lit_mask", "multiview_cases", "point_sun_scores", "points_truth", "run_multiview_benchmark",
           "score_case", "scores", "summarise", "true_lit", "truth_of"]
