"""§7.1's local model on `sunlit bench make --kind multiview` cases: Levin et al.'s matting Laplacian (an
offset per 3 x 3 window, the default) against Bousseau et al.'s ``s = a^T I`` (no offset,
:func:`sunlit.lighting.multiview.propagation.illumination_laplacian`), with the case's probe and sun.

Per case the method runs once (COLMAP, §5, §6: `sunlit.pipelines.rich_intrinsics.run_method`) and §7 is
redone on the three scored views (first, middle, last registered) with each model; scored as `bench run
--method rich-intrinsics` scores (reflectance si-MSE over the single view's, sun-visibility IoU, the
total's si-MSE; medians over the views).

Fills docs/benchmarks.md, "§7.1 with Bousseau's model (issue 29; 2026-12-24)":

    .venv/bin/python experiments/multiview_propagation_model.py /work/bench/mv_foliage /tmp/colour_mv

The real capture's patches with each model: `experiments/multiview_real_eval.py` (the default), and the
same with `propagate_illumination` given `matting_laplacian` or `illumination_laplacian`.
"""
from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np


def score_models(case: Path) -> dict:
    import sunlit.lighting.multiview.propagation as pr
    from sunlit.bench import multiview_run as mr
    from sunlit.io.images import read_image
    from sunlit.lighting.decomposition import decompose
    from sunlit.lighting.envmap.equirect import rotate_envmap
    from sunlit.lighting.multiview.layers import layers_for_view
    from sunlit.options import IntrinsicsRequest
    from sunlit.pipelines.rich_intrinsics import run_method
    cams = json.loads((case / "cameras.json").read_text())["views"]
    W2C = {c["name"]: np.asarray(c["world_to_camera"], np.float64) for c in cams}
    saved = {}
    import sunlit.pipelines.rich_intrinsics as ri
    orig_layers = ri.layers_for_view

    def spy(view, rec, S_pts, sun_pts, sky, ind, used, normals=None, **kw):
        saved.setdefault("args", (S_pts, sun_pts, sky, ind, used, normals))
        return orig_layers(view, rec, S_pts, sun_pts, sky, ind, used, normals=normals, **kw)
    ri.layers_for_view = spy
    try:
        with tempfile.TemporaryDirectory() as td:
            reg = mr._reconstruct_once(case, Path(td) / "sparse")
            views = list(dict.fromkeys([reg[0], reg[len(reg) // 2], reg[-1]]))
            tr, _ = mr.truth_of(case, reg[0])
            env = read_image(case / "probe.exr")
            if reg[0] != cams[0]["name"]:
                env = rotate_envmap(env, W2C[reg[0]][:3, :3] @ W2C[cams[0]["name"]][:3, :3].T)
            req = IntrinsicsRequest(photos=case / "photos", output=Path("/nonexistent"), envmap=case / "probe.exr",
                                    sun_dir=tuple(tr.lighting["sun_direction"]), views=tuple(views),
                                    sun_irradiance=tuple(tr.lighting["sun_irradiance"]), reference_view=reg[0],
                                    colmap=Path(td) / "sparse", progress=False)
            st = run_method(req, env)
    finally:
        ri.layers_for_view = orig_layers
    orig = pr.propagate_illumination
    out = {}
    for name, form in (("levin", pr.matting_laplacian), ("bousseau", pr.illumination_laplacian)):
        pr.propagate_illumination = lambda image, idx, s, w=1.0, L=None, _f=form: orig(image, idx, s, w, _f(image))
        rows = []
        try:
            for n in views:
                view = st.rec.views[st.rec.view(n)]
                S_pts, sun_pts, sky, ind, used, normals = saved["args"]
                layers, _ = layers_for_view(view, st.rec, S_pts, sun_pts, sky, ind, used, normals=normals)
                tf, truth = mr.truth_of(case, n)
                valid = tf.depth > 0
                cos = np.clip(tf.normal @ np.asarray(tf.lighting["sun_direction"]), 0, None)
                lt = mr.true_lit(tf.shading_sun, cos, valid, float(np.mean(tf.lighting["sun_irradiance"])))
                sc = mr.scores(layers, truth, valid)
                single = mr.si_mse(decompose(view.image, "sun_matte", normal=tf.normal).albedo, truth["reflectance"],
                                   valid)
                rows.append([sc["reflectance_si_mse"], single, mr.iou(mr.lit_mask(layers["sun"], cos, valid), lt),
                             sc["total_si_mse"]])
        finally:
            pr.propagate_illumination = orig
        r = np.array(rows)
        out[name] = {"reflectance_ratio": float(np.median(r[:, 0]) / np.median(r[:, 1])),
                     "sun_iou": float(np.median(r[:, 2])), "total_si_mse": float(np.median(r[:, 3]))}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("roots", nargs="+", type=Path, help="multiview benchmark folders")
    ap.add_argument("--json", type=Path, help="also write the numbers here")
    a = ap.parse_args(argv)
    from sunlit.bench.multiview_run import multiview_cases
    res = {}
    for root in a.roots:
        for case in multiview_cases(root):
            res[f"{root.name}/{case.name}"] = r = score_models(case)
            print(f"{root.name}/{case.name}: " + "; ".join(
                f"{k}: reflectance {v['reflectance_ratio']:.3f}x, IoU {v['sun_iou']:.3f}, total {v['total_si_mse']:.5f}"
                for k, v in r.items()), flush=True)
    if a.json:
        a.json.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
