"""``sunlit dataset show``: a contact sheet of a BOP dataset (:func:`draw_dataset`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sunlit.errors import InputFileError
from sunlit.io import bop


def draw_dataset(root, count: int = 12, columns: int = 4, width: int = 320) -> np.ndarray:
    """A contact sheet (8-bit RGB) of the first ``count`` images: each visible mask tinted,
    its visible box, and the model's axes (x red, y green, z blue; half the diameter long)
    projected with the annotation's pose."""
    import cv2
    root = Path(root)
    info_models = bop.read_models_info(root / "models" / "models_info.json")
    tiles = []
    palette = [(255, 80, 80), (80, 220, 80), (80, 140, 255), (255, 200, 60), (220, 80, 255), (60, 220, 220)]
    for d in sorted(p for p in (root / "train_pbr").iterdir() if p.is_dir()):
        cams = bop.read_scene_camera(d / "scene_camera.json")
        gts = bop.read_scene_gt(d / "scene_gt.json")
        infos = bop.read_scene_gt_info(d / "scene_gt_info.json")
        for im in sorted(set(cams) & set(gts) & set(infos), key=int):
            if len(tiles) >= count:
                break
            i = int(im)
            rgb_path = d / "rgb" / f"{i:06d}.png"
            img = bop.read_png(rgb_path, "rgb")
            if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
                raise InputFileError(f"{rgb_path}: is not an 8-bit RGB PNG (BOP's rgb images are)")
            img = img.astype(np.float32)
            K = cams[im]["cam_K"]            # BOP's: integer coordinates are pixel centres
            for k in range(len(gts[im])):
                c = np.array(palette[k % len(palette)], np.float32)
                mask_path = d / "mask_visib" / f"{i:06d}_{k:06d}.png"
                v = bop.read_png(mask_path, "mask_visib") > 0
                if v.shape != img.shape[:2]:
                    raise InputFileError(f"{mask_path}: is {v.shape[1::-1] if v.ndim > 1 else v.shape}, not the "
                                         f"{img.shape[1]}x{img.shape[0]} of its rgb image")
                img[v] = 0.55 * img[v] + 0.45 * c
            s = width / img.shape[1]
            img = cv2.resize(np.clip(img, 0, 255).astype(np.uint8), None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
            for k, (gt, info) in enumerate(zip(gts[im], infos[im])):
                x, y, w, h = info["bbox_visib"]
                if w > 0:
                    cv2.rectangle(img, (int(x * s), int(y * s)), (int((x + w) * s), int((y + h) * s)),
                                  palette[k % len(palette)], 1)
                R, t = gt["cam_R_m2c"], gt["cam_t_m2c"]
                if gt["obj_id"] not in info_models:
                    raise InputFileError(f"{d / 'scene_gt.json'} image {im} object {k}: obj_id {gt['obj_id']} is not "
                                         f"in {root / 'models' / 'models_info.json'}")
                L = 0.5 * info_models[gt["obj_id"]]["diameter"]
                P = np.vstack([t] + [t + L * R[:, a] for a in range(3)])
                if np.all(P[:, 2] > 1):
                    uv = (P[:, :2] / P[:, 2:3]) @ np.diag([K[0, 0], K[1, 1]]) + [K[0, 2], K[1, 2]]
                    # OpenCV's coordinates of the sheet (pixel centres at integers, as cam_K's): a point
                    # at u in the image is at (u + 0.5) * s - 0.5 in the resized tile; far-off ends
                    # (a pose that is wrong) are clipped to what OpenCV draws
                    px = np.clip(np.nan_to_num((uv + 0.5) * s - 0.5), -1e6, 1e6).round().astype(int)
                    for a, col in enumerate([(255, 0, 0), (0, 255, 0), (0, 0, 255)]):
                        cv2.line(img, tuple(px[0].tolist()), tuple(px[a + 1].tolist()), col, 1, cv2.LINE_AA)
            cv2.putText(img, f"{d.name}/{i:06d}", (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1,
                        cv2.LINE_AA)
            tiles.append(img)
    if not tiles:
        raise InputFileError(f"{root}: holds no images to show (run `sunlit dataset make` first)")
    h = max(t.shape[0] for t in tiles)
    tiles = [np.pad(t, ((0, h - t.shape[0]), (0, width - t.shape[1]), (0, 0))) for t in tiles]
    while len(tiles) % columns:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.concatenate(tiles[r:r + columns], axis=1) for r in range(0, len(tiles), columns)]
    return np.concatenate(rows, axis=0)


__all__ = ["draw_dataset"]
