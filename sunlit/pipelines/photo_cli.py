"""``sunlit calibrate`` and ``sunlit decompose``: the photo-only steps on
their own, with pictures (vanishing lines and layout; albedo / shading / sun
matte) and SPEC files a later ``--scene DIR`` can use."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from sunlit.errors import ParameterError
from sunlit.io.atomic import atomic_output
from sunlit.io.images import linear_to_srgb, srgb_to_linear, write_image
from sunlit.io.scene_folder import SceneFolder, load_scene_folder, write_scene_folder

AXIS_COLOURS = [(0, 0, 255), (0, 200, 0), (255, 128, 0)]   # BGR per vanishing direction


def _check_picture(path):
    if path is not None and Path(path).suffix.lower() not in (".png", ".jpg", ".jpeg"):
        raise ParameterError(f"-o {path}: the picture must be .png or .jpg")


def _bgr8(image):
    return (linear_to_srgb(np.clip(image[..., :3], 0, 1)) * 255).astype(np.uint8)[..., ::-1].copy()


def _write_bgr(path, img):
    with atomic_output(path) as tmp:
        if not cv2.imwrite(str(tmp), img):
            raise ParameterError(f"{path}: could not write the picture")


def draw_calibration(image, cal, layout, segs, path):
    """Segments coloured by vanishing direction (grey: none), the horizon
    (yellow) and the layout's face boundaries (white)."""
    from sunlit.geometry.layout import label_boundaries
    from sunlit.geometry.vanishing import score_frame
    img = _bgr8(image)
    if layout is not None:
        lab = layout.labels
        b = cv2.dilate(label_boundaries(lab).astype(np.uint8), np.ones((2, 2), np.uint8)) > 0
        img[b] = (255, 255, 255)
        img[lab < 0] = (0.5 * img[lab < 0] + 0.5 * np.array([255, 0, 255])).astype(np.uint8)
    _, axis = score_frame(segs, cal.camera.K, cal.rotation)
    lw = max(1, round(image.shape[1] / 500))
    for p0, p1, ax in zip(segs.p0, segs.p1, axis):
        col = AXIS_COLOURS[ax] if ax >= 0 else (128, 128, 128)
        cv2.line(img, tuple(int(x) for x in p0), tuple(int(x) for x in p1), col, lw, cv2.LINE_AA)
    hz = cal.horizon()
    w = image.shape[1]
    if abs(hz[1]) > 1e-9:
        y0, y1 = -hz[2] / hz[1], -(hz[0] * w + hz[2]) / hz[1]
        cv2.line(img, (0, int(y0)), (w, int(y1)), (0, 255, 255), lw, cv2.LINE_AA)
    txt = (f"fov {cal.camera.fov_deg('horizontal'):.1f} deg ({cal.focal_source}); "
           "lines by direction red/green/blue; horizon yellow; layout white; openings magenta")
    cv2.putText(img, txt, (8, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.35 * lw, (255, 255, 255), 1, cv2.LINE_AA)
    _write_bgr(path, img)


def calibrate_cli(image, fov_deg=None, K=None, camera_height=1.6, overlay=None, scene_out=None) -> dict:
    """Camera, up direction and layout of a photo; JSON record, optional
    overlay picture and a SPEC scene folder (camera.json, depth.exr,
    normal.exr and the image)."""
    from sunlit.geometry.layout import estimate_layout
    from sunlit.geometry.vanishing import detect_segments
    from sunlit.pipelines.photo import calibrate_step
    _check_picture(overlay)
    scene = load_scene_folder(None, image=image)
    cal = calibrate_step(scene, fov_deg=fov_deg, K=None if K is None else np.asarray(K, float))
    segs = detect_segments(scene.image)
    layout = estimate_layout(cal, scene.image, segs=segs, camera_height=camera_height)
    rec = cal.to_json()
    rec.update({"camera_height": camera_height, "layout": layout.to_json(),
                "floor_plane": {"point": cal.floor_plane(camera_height).point.tolist(),
                                "normal": cal.floor_normal.tolist()}})
    if overlay is not None:
        draw_calibration(scene.image, cal, layout, segs, overlay)
        rec["overlay"] = str(overlay)
    if scene_out is not None:
        write_scene_folder(scene_out, SceneFolder(path=None, image=scene.image, camera=cal.camera,
                                                  depth=layout.depth, normal=layout.normal))
        rec["scene_folder"] = str(scene_out)
    return rec


def decompose_cli(image, out_dir, scene_dir=None, method="sun_matte", fov_deg=None, K=None,
                  camera_height=1.6) -> dict:
    """Albedo, shading (and its sun / environment split) of a photo into
    ``out_dir`` as SPEC maps, plus ``decomposition.png`` to look at.

    Surfaces (where reflectance may change and each sun/shadow ratio holds)
    come from the scene folder's normals when given, else from the layout of
    ``sunlit calibrate``; when no vanishing points are found the whole photo
    is one surface (noted)."""
    from sunlit.lighting.decomposition import decompose
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ParameterError(f"-o {out_dir}: exists and is not a folder")
    scene = load_scene_folder(scene_dir, image=image) if scene_dir is not None \
        else load_scene_folder(None, image=image)
    notes, labels = [], None
    if scene.normal is None:
        from sunlit.geometry.layout import estimate_layout
        from sunlit.pipelines.photo import calibrate_step
        try:
            cal = calibrate_step(scene, fov_deg=fov_deg, K=None if K is None else np.asarray(K, float))
            labels = estimate_layout(cal, scene.image, camera_height=camera_height).labels
        except ParameterError as exc:
            notes.append(f"no layout ({exc}); the photo is treated as one surface")
    dec = decompose(scene.image, method, labels=labels, normal=scene.normal)
    out = SceneFolder(path=None, image=scene.image, albedo=dec.albedo, shading=dec.shading,
                      shading_sun=dec.shading_sun if method != "retinex" else None,
                      shading_env=dec.shading_env if method != "retinex" else None)
    write_scene_folder(out_dir, out)
    enc = lambda x: linear_to_srgb(np.clip(x, 0, 1))
    s_max = max(float(np.percentile(dec.shading, 99)), 1e-6)
    tiles = [enc(scene.image), enc(dec.albedo), enc(dec.shading / s_max),
             np.repeat(dec.sun_alpha[..., None], 3, axis=2)]
    write_image(out_dir / "decomposition.png", srgb_to_linear(np.concatenate(tiles, axis=1)))
    rec = {"folder": str(out_dir), **dec.record(), "notes": notes + dec.notes,
           "files": sorted(p.name for p in out_dir.iterdir())}
    return rec


__all__ = ["calibrate_cli", "decompose_cli", "draw_calibration"]
