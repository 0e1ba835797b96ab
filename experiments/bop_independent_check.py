"""BOP masks against the models rasterised from BOP's own definition (issue 28).

Fills docs/benchmarks.md, section "BOP as bop_toolkit reads it (issue 28)": the median and
minimum IoU of every object's ``mask`` with its model projected the BOP way, the share of
``mask_visib`` (the render) inside it, and for the objects nothing hides the IoU of ``mask_visib``
itself, for ``cam_K`` as written and half a pixel off:

    .venv/bin/python experiments/bop_independent_check.py DATASET [--shift 0.5] [--json] [--draw FRAME.png]

Nothing here comes from sunlit: the files are read with ``json`` and OpenCV, the models by the
ASCII PLY reader below, and each model is projected as bop_toolkit's renderer and
``misc.project_pts`` do: ``x = K (R X + t)`` with ``X`` the model's vertices in mm, ``K`` =
``cam_K``, ``R`` = ``cam_R_m2c``, ``t`` = ``cam_t_m2c`` (mm), pixel ``(u, v) = (x0 / x2, x1 /
x2)`` with OpenCV's convention (integer coordinates are pixel centres: pixel (col, row) is in
the silhouette when the point (col, row) lies in a projected triangle). ``--shift S`` adds S to
cx and cy first (0.5: the dataset read as if its cam_K had SPEC's half pixel still in it).
``--draw`` writes the image with the largest object, its annotations drawn by this code (the
README's frame): ``mask_visib`` tinted, the rasterised model's outline in yellow, ``bbox_visib``
in white, and that object enlarged 4x beside it.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def read_ascii_ply(path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (x, y, z: the first three vertex properties) and triangles (polygons fanned) of an
    ASCII PLY file."""
    lines = Path(path).read_text().splitlines()
    if lines[0].strip() != "ply" or lines[1].split()[1] != "ascii":
        raise ValueError(f"{path}: not an ASCII PLY")
    counts, k = {}, 2
    while lines[k].strip() != "end_header":
        w = lines[k].split()
        if w[0] == "element":
            counts[w[1]] = int(w[2])
        k += 1
    nv, nf = counts["vertex"], counts.get("face", 0)
    body = lines[k + 1:]
    V = np.array([[float(x) for x in ln.split()[:3]] for ln in body[:nv]])
    tris = []
    for ln in body[nv:nv + nf]:
        idx = [int(x) for x in ln.split()]
        n, poly = idx[0], idx[1:]
        tris += [(poly[0], poly[j], poly[j + 1]) for j in range(1, n - 1)]
    return V, np.array(tris, np.int64).reshape(-1, 3)


def rasterise(V_mm, F, K, R, t_mm, W, H) -> np.ndarray:
    """(H, W) bool: the pixels whose integer coordinate (col, row) lies in a projected triangle
    in front of the camera (edges included)."""
    x = (np.asarray(V_mm) @ np.asarray(R).T + np.asarray(t_mm)) @ np.asarray(K).T
    z = x[:, 2]
    uv = x[:, :2] / np.where(z > 0, z, 1.0)[:, None]
    out = np.zeros((H, W), bool)
    for a, b, c in F:
        if min(z[a], z[b], z[c]) <= 0:
            continue
        p = uv[[a, b, c]]
        c0, r0 = np.ceil(p.min(axis=0)).astype(int)
        c1, r1 = np.floor(p.max(axis=0)).astype(int)
        c0, r0, c1, r1 = max(c0, 0), max(r0, 0), min(c1, W - 1), min(r1, H - 1)
        if c0 > c1 or r0 > r1:
            continue
        cc, rr = np.meshgrid(np.arange(c0, c1 + 1), np.arange(r0, r1 + 1))
        e = [(p[(i + 1) % 3, 0] - p[i, 0]) * (rr - p[i, 1]) - (p[(i + 1) % 3, 1] - p[i, 1]) * (cc - p[i, 0])
             for i in range(3)]
        eps = 1e-9
        inside = ((e[0] >= -eps) & (e[1] >= -eps) & (e[2] >= -eps)) | ((e[0] <= eps) & (e[1] <= eps) & (e[2] <= eps))
        out[rr[inside], cc[inside]] = True
    return out


def _mask(path) -> np.ndarray:
    import cv2
    m = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if m is None:
        raise ValueError(f"{path}: cannot read")
    return m > 0


def check(root, shift: float = 0.0) -> dict:
    """Every object of the dataset: IoU of ``mask`` with the rasterised model, and the share of
    ``mask_visib`` inside it (occluded parts are outside mask_visib, so that share, not an IoU)."""
    root = Path(root)
    models: dict = {}
    ious, inside, ious_v, rows = [], [], [], []
    for d in sorted(p for p in (root / "train_pbr").iterdir() if p.is_dir()):
        cams = json.loads((d / "scene_camera.json").read_text())
        gts = json.loads((d / "scene_gt.json").read_text())
        for im in sorted(gts, key=int):
            K = np.asarray(cams[im]["cam_K"], np.float64).reshape(3, 3)
            K[0, 2] += shift
            K[1, 2] += shift
            i = int(im)
            for k, gt in enumerate(gts[im]):
                oid = gt["obj_id"]
                if oid not in models:
                    models[oid] = read_ascii_ply(root / "models" / f"obj_{oid:06d}.ply")
                m = _mask(d / "mask" / f"{i:06d}_{k:06d}.png")
                v = _mask(d / "mask_visib" / f"{i:06d}_{k:06d}.png")
                H, W = m.shape
                sil = rasterise(*models[oid], K, np.reshape(gt["cam_R_m2c"], (3, 3)), gt["cam_t_m2c"], W, H)
                iou = float((m & sil).sum() / max((m | sil).sum(), 1))
                vin = float((v & sil).sum() / v.sum()) if v.sum() else None
                # an object nothing hides (mask_visib is all of mask): the render itself against the model
                whole = bool(v.sum()) and v.sum() == m.sum()
                iou_v = float((v & sil).sum() / max((v | sil).sum(), 1)) if whole else None
                if m.sum():
                    ious.append(iou)
                if vin is not None:
                    inside.append(vin)
                if iou_v is not None:
                    ious_v.append(iou_v)
                rows.append({"chunk": d.name, "im": i, "gt": k, "obj_id": oid, "px": int(m.sum()),
                             "iou_mask": iou, "visib_inside": vin, "iou_visib_unhidden": iou_v})
    return {"dataset": str(root), "cx_cy_shift": shift, "objects": len(rows),
            "iou_median": float(np.median(ious)) if ious else None, "iou_min": min(ious) if ious else None,
            "visib_inside_median": float(np.median(inside)) if inside else None,
            "visib_inside_min": min(inside) if inside else None,
            "unhidden_objects": len(ious_v), "iou_visib_unhidden_median": float(np.median(ious_v)) if ious_v else None,
            "iou_visib_unhidden_min": min(ious_v) if ious_v else None, "per_object": rows}


def draw(root, out, shift: float = 0.0, zoom: int = 4) -> None:
    """The image of the first chunk with the largest object, its annotations drawn by this module
    (docstring), and beside it that object ``zoom`` times enlarged (nearest pixel)."""
    import cv2
    root = Path(root)
    d = sorted(p for p in (root / "train_pbr").iterdir() if p.is_dir())[0]
    cams = json.loads((d / "scene_camera.json").read_text())
    gts = json.loads((d / "scene_gt.json").read_text())
    infos = json.loads((d / "scene_gt_info.json").read_text())
    im = max(infos, key=lambda k: max([o["px_count_visib"] for o in infos[k]], default=-1))
    i = int(im)
    img = cv2.imread(str(d / "rgb" / f"{i:06d}.png")).astype(np.float32)
    K = np.asarray(cams[im]["cam_K"], np.float64).reshape(3, 3)
    K[:2, 2] += shift
    tints = [(80, 80, 255), (80, 220, 80), (255, 140, 80), (60, 200, 255)]
    lines = []
    for k, gt in enumerate(gts[im]):
        v = _mask(d / "mask_visib" / f"{i:06d}_{k:06d}.png")
        img[v] = 0.55 * img[v] + 0.45 * np.array(tints[k % len(tints)], np.float32)
        V, F = read_ascii_ply(root / "models" / f"obj_{gt['obj_id']:06d}.ply")
        sil = rasterise(V, F, K, np.reshape(gt["cam_R_m2c"], (3, 3)), gt["cam_t_m2c"], img.shape[1], img.shape[0])
        lines.append((cv2.findContours(sil.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)[0],
                      infos[im][k]["bbox_visib"]))
    img = np.clip(img, 0, 255).astype(np.uint8)
    for contours, (x, y, w, h) in lines:
        cv2.drawContours(img, contours, -1, (0, 255, 255), 1)
        if w > 0:
            cv2.rectangle(img, (x, y), (x + w - 1, y + h - 1), (255, 255, 255), 1)
    x, y, w, h = max((o["bbox_visib"] for o in infos[im]), key=lambda b: b[2] * b[3])
    m = max(w, h) // 2 + 4
    cx, cy = x + w // 2, y + h // 2
    crop = img[max(cy - m, 0):cy + m, max(cx - m, 0):cx + m]
    crop = cv2.resize(crop, None, fx=zoom, fy=zoom, interpolation=cv2.INTER_NEAREST)
    side = np.zeros((img.shape[0], crop.shape[1], 3), np.uint8)
    side[:min(crop.shape[0], img.shape[0])] = crop[:img.shape[0]]
    cv2.imwrite(str(out), np.concatenate([img, side], axis=1))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", help="a BOP dataset folder (camera.json, models/, train_pbr/)")
    ap.add_argument("--shift", type=float, default=0.0, help="added to cam_K's cx and cy first (px)")
    ap.add_argument("--json", action="store_true", help="the whole report (every object) as JSON")
    ap.add_argument("--draw", metavar="PNG", help="also an image with its annotations drawn by this code")
    a = ap.parse_args(argv)
    if a.draw:
        draw(a.dataset, a.draw, a.shift)
    r = check(a.dataset, a.shift)
    if a.json:
        json.dump(r, sys.stdout, indent=1)
        print()
    else:
        print(f"{r['dataset']}: {r['objects']} objects, cx/cy shift {r['cx_cy_shift']:+g} px: mask IoU median "
              f"{r['iou_median']:.4f} min {r['iou_min']:.4f}; mask_visib inside median "
              f"{r['visib_inside_median']:.4f} min {r['visib_inside_min']:.4f}; the render (mask_visib) of the "
              f"{r['unhidden_objects']} objects nothing hides: IoU median {r['iou_visib_unhidden_median'] or 0:.4f} "
              f"min {r['iou_visib_unhidden_min'] or 0:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
