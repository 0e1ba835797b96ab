"""``sunlit dataset check``: every file of a BOP dataset checked against the others (:func:`check_dataset`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sunlit.errors import InputFileError
from sunlit.geometry.silhouette import posed_silhouette, projected_silhouette
from sunlit.io import bop
from sunlit.io.files import optional_input


def _models_vs_render(root: Path, models: dict, problems: list):
    """Each model file against what the renderer imported of its object (models_rendered.json,
    sunlit's: a dataset without it is not compared, None): the same surface - as many distinct
    triangles (vertex sets: Blender's importers drop a face given twice, which adds nothing to a
    silhouette or a depth) - and bounds within 1 um. True when all agree; the disagreements
    appended to ``problems``."""
    path = root / "models" / "models_rendered.json"
    if optional_input(path) is None:
        return None
    ok = True
    for k, r in bop.read_models_rendered(path).items():
        if k not in models:
            continue
        V, F = models[k]
        lo, hi = V.min(axis=0), V.max(axis=0)
        tol = 1e-3 + 1e-6 * float(np.max(hi - lo))
        distinct = len(np.unique(np.sort(F, axis=1), axis=0))
        off = max(np.abs(lo - r["min_mm"]).max(), np.abs(hi - r["max_mm"]).max())
        if distinct != r["distinct_triangles"] or off > tol:
            ok = False
            problems.append(f"{root / 'models' / f'obj_{k:06d}.ply'}: {len(V)} vertices, {len(F)} triangles "
                            f"({distinct} distinct), bounds {np.round(lo, 3).tolist()}..{np.round(hi, 3).tolist()} "
                            f"mm; the rendered object had {r['vertices']} vertices, {r['triangles']} triangles "
                            f"({r['distinct_triangles']} distinct), bounds "
                            f"{np.round(r['min_mm'], 3).tolist()}..{np.round(r['max_mm'], 3).tolist()} mm")
    return ok


def check_dataset(root, limit: int | None = None, progress: bool = True) -> dict:
    """``sunlit dataset check``: every file of a BOP dataset against the others.

    Per image: rgb and depth exist with one size; per object: the masks are 0/255 of that
    size, ``mask_visib`` lies inside ``mask``; the counts, boxes and ``visib_fract`` of
    scene_gt_info are the masks'; the model projected with ``cam_R_m2c``/``cam_t_m2c``/
    ``cam_K`` (read back to SPEC's K, :func:`sunlit.io.bop.spec_K`: BOP's integer pixel
    coordinates are pixel centres; :func:`projected_silhouette`, independent of the renderer) overlaps ``mask``
    with IoU >= 0.9 and holds >= 98% of ``mask_visib``; the depth PNG at the visible pixels is
    the model's depth under the pose (ray cast) within 5 mm for >= 95% of them; the COCO file
    (``scene_gt_coco.json``, when there is one: BOP does not require it) has one annotation per
    visible object with the mask's RLE (pycocotools' compressed string, or COCO's
    uncompressed counts; matched by ``gt_index``, else by
    category and box, as other writers leave it out); every image shows at least one object;
    each model file is the mesh that was rendered (models_rendered.json, when there is one:
    :func:`_models_vs_render`). Returns the problems found (an empty list: clean), the images
    without a visible object and the per-object IoUs."""
    from tqdm import tqdm

    from sunlit.io.objects import read_mesh_arrays
    root = Path(root)
    if not (root / "camera.json").exists() or not (root / "train_pbr").is_dir():
        raise InputFileError(f"{root}: is not a BOP dataset (no camera.json and train_pbr/)")
    info_models = bop.read_models_info(root / "models" / "models_info.json")
    models = {}
    for k in info_models:
        p = root / "models" / f"obj_{k:06d}.ply"
        if optional_input(p) is None:
            raise InputFileError(f"{p}: missing (models_info.json lists object {k})")
        models[k] = read_mesh_arrays(p, "BOP model")
    problems, ious, visin, depth_ok, n_obj, n_img, empty = [], [], [], [], 0, 0, []
    recipe = optional_input(root / "dataset.json")
    if recipe is not None and isinstance(made := bop.read_json_file(recipe, "dataset recipe"), dict) \
            and made.get("version") == 1:
        problems.append(f"{recipe}: made by sunlit before issue 28 (version 1): its cam_K is SPEC's K, half a pixel "
                        "off for BOP's tools (cx, cy 0.5 too large); make it again")
    match = _models_vs_render(root, models, problems)
    chunks = sorted(d for d in (root / "train_pbr").iterdir() if d.is_dir())
    for d in chunks:
        cams = bop.read_scene_camera(d / "scene_camera.json")
        gts = bop.read_scene_gt(d / "scene_gt.json")
        infos = bop.read_scene_gt_info(d / "scene_gt_info.json")
        coco = optional_input(d / "scene_gt_coco.json")
        coco_by = bop.read_coco(coco) if coco is not None else {}
        if not (set(cams) == set(gts) == set(infos)):
            problems.append(f"{d.name}: scene_camera, scene_gt and scene_gt_info list different images")
        ims = sorted(set(cams) & set(gts) & set(infos), key=int)
        ims = ims[:limit] if limit else ims
        for im in tqdm(ims, desc=f"check {d.name}", unit="image", disable=not progress):
            n_img += 1
            i = int(im)
            where = f"{d.name}/{i:06d}"
            rgb = bop.read_png(d / "rgb" / f"{i:06d}.png", "rgb")
            depth = bop.read_png(d / "depth" / f"{i:06d}.png", "depth")
            H, W = rgb.shape[:2]
            if depth.shape != (H, W) or depth.dtype != np.uint16:
                problems.append(f"{where}: depth is not a {W}x{H} uint16 PNG")
                continue
            cam = cams[im]
            K, scale = cam["K"], cam["depth_scale"]        # SPEC's K: cam_K with the half pixel back
            if "cam_R_w2c" in cam and abs(np.linalg.det(cam["cam_R_w2c"]) - 1) > 1e-4:
                problems.append(f"{where}: cam_R_w2c is not a rotation")
            if len(gts[im]) != len(infos[im]):
                problems.append(f"{where}: scene_gt lists {len(gts[im])} objects, scene_gt_info {len(infos[im])}")
            vis_coco = 0
            for k, (gt, info) in enumerate(zip(gts[im], infos[im])):
                n_obj += 1
                w2 = f"{where} object {k}"
                R, t = gt["cam_R_m2c"], gt["cam_t_m2c"]
                if gt["obj_id"] not in models:
                    problems.append(f"{w2}: obj_id {gt['obj_id']} has no model")
                    continue
                if abs(np.linalg.det(R) - 1) > 1e-4 or not np.allclose(R @ R.T, np.eye(3), atol=1e-4):
                    problems.append(f"{w2}: cam_R_m2c is not a rotation")
                mask = bop.read_png(d / "mask" / f"{i:06d}_{k:06d}.png", "mask")
                vis = bop.read_png(d / "mask_visib" / f"{i:06d}_{k:06d}.png", "mask_visib")
                if mask.shape != (H, W) or vis.shape != (H, W) or not set(np.unique(mask)) <= {0, 255} \
                        or not set(np.unique(vis)) <= {0, 255}:
                    problems.append(f"{w2}: masks are not {W}x{H} 0/255 PNGs")
                    continue
                m, v = mask > 0, vis > 0
                expect = {"px_count_all": int(m.sum()), "px_count_visib": int(v.sum()),
                          "px_count_valid": int((m & (depth > 0)).sum()),
                          "bbox_obj": bop.mask_bbox(m), "bbox_visib": bop.mask_bbox(v)}
                for key, val in expect.items():
                    if info.get(key) != val:
                        problems.append(f"{w2}: {key} is {info.get(key)}, the masks give {val}")
                vf = v.sum() / m.sum() if m.sum() else 0.0
                if abs(info["visib_fract"] - vf) > 1e-6:
                    problems.append(f"{w2}: visib_fract {info.get('visib_fract')} != {vf:.6f}")
                if (v & ~m).sum() > 0.02 * max(v.sum(), 1):
                    problems.append(f"{w2}: mask_visib is not inside mask ({int((v & ~m).sum())} px outside)")
                Vmm, Fm = models[gt["obj_id"]]
                sil = projected_silhouette(Vmm, Fm, R, t, K, W, H)
                iou = (m & sil).sum() / max((m | sil).sum(), 1)
                ious.append(float(iou))
                if m.sum() and iou < 0.9:
                    problems.append(f"{w2}: mask and the model projected with cam_R_m2c/cam_t_m2c/cam_K overlap "
                                    f"with IoU {iou:.3f} < 0.9")
                if v.sum():
                    import cv2
                    inside = (v & cv2.dilate(sil.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)).sum()
                    visin.append(inside / v.sum())
                    if inside < 0.98 * v.sum():
                        problems.append(f"{w2}: {100 * (1 - inside / v.sum()):.1f}% of mask_visib lies outside the "
                                        "projected model")
                    zm = posed_silhouette(Vmm @ R.T + t, Fm, K, W, H)[1][v]
                    zd = depth[v] * scale
                    good = np.isfinite(zm) & (np.abs(zd - zm) <= 5.0)
                    depth_ok.append(good.mean())
                    if good.mean() < 0.95:
                        problems.append(f"{w2}: depth differs from the posed model's by > 5 mm at "
                                        f"{100 * (1 - good.mean()):.0f}% of the visible pixels")
                    vis_coco += 1
                    if coco is not None:
                        # ours carry gt_index; other writers' (BlenderProc) are matched by id and box
                        ann = [a for a in coco_by.get(i, []) if a.get("gt_index", k) == k
                               and a.get("category_id") == gt["obj_id"] and a.get("bbox") == info.get("bbox_visib")]
                        seg = ann[0].get("segmentation") if ann else None
                        if not bop.rle_matches(seg, v):
                            problems.append(f"{w2}: the COCO annotation is missing or its RLE is not mask_visib")
            if not vis_coco:
                empty.append(where)
                problems.append(f"{where}: no object is visible in the image (every mask_visib is empty)")
            if coco is not None and len(coco_by.get(i, [])) != vis_coco:
                problems.append(f"{where}: COCO has {len(coco_by.get(i, []))} annotations, {vis_coco} objects are "
                                "visible")
    return {"images": n_img, "objects": n_obj, "problems": problems, "images_without_objects": empty,
            "models_match_render": match,
            "iou_median": float(np.median(ious)) if ious else None, "iou_min": min(ious) if ious else None,
            "visib_inside_min": float(min(visin)) if visin else None,
            "depth_agreement_min": float(min(depth_ok)) if depth_ok else None}


__all__ = ["check_dataset"]
