"""Real captures, issue 29: multi-view layers scored on hand-marked patches.

A capture folder (``experiments/data/<name>/``) holds the photos and ``patches.json``: per patch a view,
the material, two polygons (pixel ``[col, row]`` corners of the committed photo) of that one material in
shadow and in sun, and what casts the shadow. Per patch, medians over each polygon of:

- the photo's luminance (linear, Rec. 709 weights): ``photo = I(shadow) / I(sun)``;
- the reflectance layer's: ``reflectance = R(shadow) / R(sun)``, and per channel;
- the sun layer's: ``sun = S_sun(shadow) / S_sun(sun)``; and the total illumination's.

Issue 29's targets: the reflectance ratio within [0.8, 1.25] (the shadow taken out of the reflectance)
and the sun layer's ratio at most 1.3 x the photo's (the sun layer carries the shadow).

Two ways in:

- ``--layers DIR``: score a folder ``sunlit intrinsics`` wrote (record.json names each view's folder);
- ``--colmap MODEL`` (e.g. a layers folder's ``sparse/0``): run the method's steps here (``run_method``,
  ``--sky perez --sun auto``, the patches' views) on that model, and also report, per patch, the
  reconstructed points the view sees inside each polygon: how many, their sun visibility from the
  proxy's shadow rays (``v_init``) and after §6 (``v``), and how many §6 used (kept clusters).
  ``--visibility proxy`` runs the ablation without §6; ``--paper-layers`` §7.1-§7.2 as the paper writes
  them (not §6's visibility at the pixels), ``--total-from-visibility`` the layers themselves from it
  (docs/benchmarks.md, "§6's visibility at the pixels").

    .venv/bin/python experiments/multiview_real_eval.py experiments/data/lund_street --layers /tmp/layers
    .venv/bin/python experiments/multiview_real_eval.py experiments/data/lund_street --colmap /tmp/layers/sparse/0

Prints a table; ``--json FILE`` writes the rows. Fills docs/benchmarks.md, section "Real captures with
foliage shadows (issue 29 items 1-2; 2026-12-24)".
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

LUMA = np.array([0.2126, 0.7152, 0.0722])
REFLECTANCE_RANGE = (0.8, 1.25)
SUN_FACTOR = 1.3


def read_patches(folder: Path) -> list:
    data = json.loads((Path(folder) / "patches.json").read_text())
    if data.get("version") != 1:
        raise SystemExit(f"{folder}/patches.json: version {data.get('version')!r}, expected 1")
    return data["patches"]


def polygon_mask(poly, shape) -> np.ndarray:
    """The pixels inside ``poly`` ([[col, row], ...]) of an image of ``shape`` (H, W)."""
    import cv2
    m = np.zeros(shape[:2], np.uint8)
    cv2.fillPoly(m, [np.round(np.asarray(poly, np.float64)).astype(np.int32)], 1)
    return m.astype(bool)


def _median(img, mask):
    img = np.asarray(img, np.float64)
    return np.median(img[mask] @ LUMA), np.median(img[mask], axis=0)


def patch_ratios(patch, layers: dict) -> dict:
    """The patch's shadow / sun ratios of the photo, reflectance, sun and total layers (luminance medians;
    the reflectance per channel too). ``layers``: 'photo', 'reflectance', 'sun', 'total' (H, W, 3) linear."""
    H, W = layers["photo"].shape[:2]
    sh, su = polygon_mask(patch["shadow"], (H, W)), polygon_mask(patch["sun"], (H, W))
    if not sh.any() or not su.any():
        raise SystemExit(f"patch in {patch['view']}: a polygon holds no pixel of the {W} x {H} view")
    out = {"view": patch["view"], "material": patch["material"], "caster": patch.get("caster", ""),
           "pixels": [int(sh.sum()), int(su.sum())]}
    for k in ("photo", "reflectance", "sun", "total"):
        (ls, cs), (lu, cu) = _median(layers[k], sh), _median(layers[k], su)
        out[k] = float(ls / max(lu, 1e-12))
        if k == "reflectance":
            out["reflectance_rgb"] = (cs / np.maximum(cu, 1e-12)).tolist()
    out["reflectance_ok"] = bool(REFLECTANCE_RANGE[0] <= out["reflectance"] <= REFLECTANCE_RANGE[1])
    out["sun_ok"] = bool(out["sun"] <= SUN_FACTOR * out["photo"])
    return out


def layers_from_folder(folder: Path, data: Path, view: str) -> dict:
    from sunlit.io.images import read_image
    rec = json.loads((folder / "record.json").read_text())
    if view not in rec["views"]:
        raise SystemExit(f"{folder}: view {view} was not decomposed ({', '.join(rec['views'])})")
    d = folder / rec["views"][view]["folder"]
    L = {k: read_image(d / f"{k}.exr") for k in ("reflectance", "sun", "sky", "indirect")}
    L["total"] = L["sun"] + L["sky"] + L["indirect"]
    L["photo"] = read_image(data / view)
    return L


def point_stats(st, view_name, patch, I_pts) -> dict:
    """The points the view sees inside the patch's polygons: their count, median v_init and v (§6), how
    many §6 used, and the median luminance of their own reflectance ``I / S_total`` (before propagation)."""
    from sunlit.lighting.multiview.propagation import constraint_pixels
    rec = st.rec
    view = rec.views[rec.view(view_name)]
    vis = rec.visibility[:, rec.views.index(view)] & st.keep
    idx, which = constraint_pixels(view.camera, view.world_to_camera, rec.points, vis)
    H, W = view.image.shape[:2]
    il = st.illum
    v_init = il.v_sun_init
    v = v_init if st.visibility is None else st.visibility.v_sun
    used = st.keep if st.visibility is None else st.keep & st.visibility.used
    R = I_pts / np.maximum(v[:, None] * il.sun_hat + il.sky + il.indirect, 1e-9)
    out = {}
    for side in ("shadow", "sun"):
        m = polygon_mask(patch[side], (H, W)).ravel()[idx]
        p = which[m]
        out[side] = {"points": int(len(p)), "used": int(used[p].sum()),
                     **{k: float(np.median(x[p])) if len(p) else None
                        for k, x in (("v_init", v_init), ("v", v), ("reflectance", R @ LUMA))}}
    sh, su = out["shadow"]["reflectance"], out["sun"]["reflectance"]
    out["reflectance_ratio"] = None if sh is None or su is None else sh / max(su, 1e-12)
    return out


def run_here(data: Path, colmap: Path, views, cache: Path | None):
    """``run_method``'s steps 1-4 (reconstruction, geometry, light, §5) on the COLMAP model; the state is
    pickled to ``cache`` (and read back from it when it exists): §6 and §7 are redone by :func:`relayer`."""
    import pickle

    from sunlit.lighting.multiview.illumination import point_radiance
    from sunlit.pipelines.rich_intrinsics import IntrinsicsRequest, run_method
    if cache is not None and cache.exists():
        return pickle.loads(cache.read_bytes())
    req = IntrinsicsRequest(photos=data, output=Path("/nonexistent"), colmap=colmap, views=tuple(views[:1]),
                            refine_visibility=False, sky="perez", sun="auto", progress=False)
    st = run_method(req, None)
    st.results = {}
    st.rec.colmap = None                    # pycolmap's model does not pickle (and is not needed here)
    I_pts = point_radiance(st.rec.points, st.rec.visibility, st.rec.views)
    if cache is not None:
        cache.write_bytes(pickle.dumps((st, I_pts)))
    return st, I_pts


def relayer(st, I_pts, views, refine: bool, casters: bool, layers: bool = True, paper_layers: bool = False,
            total_from_visibility: bool | None = None):
    """§6 (``refine``) and §7 on ``views`` from the §5 state: with ``casters`` False every point's ``v_init``
    is 1, as if the proxy cast no shadow (every caster missing from it, as an unreconstructed tree is).
    ``paper_layers``: §7.1's propagation of S_total and §7.2's separation (the pipeline's layers before
    the visibility was carried to the pixels, ``layers_for_view`` without ``v_pts``);
    ``total_from_visibility``: ``layers_for_view``'s."""
    import dataclasses

    from sunlit.pipelines.rich_intrinsics import layers_for_view, visibility_step
    il = st.illum if casters else dataclasses.replace(st.illum, v_sun_init=np.ones_like(st.illum.v_sun_init))
    sv = visibility_step(I_pts, il, st.normals, st.keep) if refine else None
    v = il.v_sun_init if sv is None else sv.v_sun
    used = st.keep if sv is None else st.keep & sv.used
    sun_pts = v[:, None] * il.sun_hat
    S_pts = sun_pts + il.sky + il.indirect
    st2 = dataclasses.replace(st, illum=il, visibility=sv, results={})
    for n in views if layers else ():
        view = st.rec.views[st.rec.view(n)]
        extra = {} if paper_layers else {"v_pts": v, "sun_hat_pts": il.sun_hat,
                                         "total_from_visibility": total_from_visibility}
        layers, _ = layers_for_view(view, st.rec, S_pts, sun_pts, il.sky, il.indirect, used, **extra)
        layers["photo"] = view.image
        st2.results[n] = (view, layers, None, None, None)
    return st2


def table(rows) -> str:
    lines = ["| view | caster | photo | reflectance (R, G, B) | sun layer | total | targets (R in [0.8, 1.25]; "
             "sun <= 1.3 photo) |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        name = r["view"] + (f" ({r['condition']})" if "condition" in r else "")
        if "reflectance" in r:
            rgb = ", ".join(f"{x:.2f}" for x in r["reflectance_rgb"])
            ok = f"{'yes' if r['reflectance_ok'] else 'no'}, {'yes' if r['sun_ok'] else 'no'}"
            lines.append(f"| {name} | {r['caster']} | {r['photo']:.2f} | {r['reflectance']:.2f} ({rgb}) | "
                         f"{r['sun']:.2f} | {r['total']:.2f} | {ok} |")
        else:
            lines.append(f"| {name} | {r['caster']} | | | | | |")
        if "points" in r:
            p = r["points"]
            f = lambda s: (f"{s['points']} pts, v_init {s['v_init']:.2f}, v {s['v']:.2f}, used {s['used']}"
                           if s["points"] else "no point")
            pr = "-" if p["reflectance_ratio"] is None else f"{p['reflectance_ratio']:.2f}"
            lines.append(f"|  | points | shadow: {f(p['shadow'])} | sun: {f(p['sun'])} | points' own R ratio {pr} "
                         "| | |")
    for cond in sorted({r.get("condition", "") for r in rows if "reflectance" in r}):
        rs = [r for r in rows if r.get("condition", "") == cond]
        lines.append(f"\n{cond or 'all'}: median reflectance ratio {np.median([r['reflectance'] for r in rs]):.2f}"
                     f" (photo {np.median([r['photo'] for r in rs]):.2f}); reflectance in range "
                     f"{sum(r['reflectance_ok'] for r in rs)}/{len(rs)}; sun layer carries the shadow "
                     f"{sum(r['sun_ok'] for r in rs)}/{len(rs)}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("data", type=Path, help="the capture folder (photos and patches.json)")
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--layers", type=Path, help="a layers folder `sunlit intrinsics` wrote")
    src.add_argument("--colmap", type=Path, help="run the method here on this COLMAP model")
    ap.add_argument("--visibility", choices=("proxy", "meanshift"), default="meanshift")
    ap.add_argument("--no-casters", action="store_true",
                    help="with --colmap: also the layers as if the proxy cast no shadow (v_init = 1)")
    ap.add_argument("--cache", type=Path, help="with --colmap: the state after §5 pickled here / read from here")
    ap.add_argument("--points-only", action="store_true", help="with --colmap: only the points' numbers (no §7)")
    ap.add_argument("--paper-layers", action="store_true",
                    help="with --colmap: §7.1-§7.2 as the paper writes them (not §6's visibility at the pixels)")
    ap.add_argument("--total-from-visibility", action="store_true",
                    help="with --colmap: the layers and S_total from §6's visibility at the pixels "
                         "(layers.TOTAL_FROM_VISIBILITY)")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    patches = read_patches(a.data)
    views = sorted({p["view"] for p in patches})
    rows = []
    if a.layers is not None:
        done = json.loads((a.layers / "record.json").read_text())["views"]
        for p in patches:
            if p["view"] not in done:
                print(f"{p['view']}: not decomposed in {a.layers}, its patch left out", file=sys.stderr)
                continue
            rows.append(patch_ratios(p, layers_from_folder(a.layers, a.data, p["view"])))
    else:
        st, I_pts = run_here(a.data, a.colmap, views, a.cache)
        conds = [("proxy casters", True)] + ([("no casters", False)] if a.no_casters else [])
        for label, casters in conds:
            s_ = relayer(st, I_pts, views, a.visibility == "meanshift", casters, layers=not a.points_only,
                         paper_layers=a.paper_layers, total_from_visibility=a.total_from_visibility or None)
            for p in patches:
                if a.points_only:
                    r = {"view": p["view"], "caster": p.get("caster", "")}
                else:
                    r = patch_ratios(p, s_.results[p["view"]][1])
                r["points"] = point_stats(s_, p["view"], p, I_pts)
                r["condition"] = label
                rows.append(r)
    print(table(rows))
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
