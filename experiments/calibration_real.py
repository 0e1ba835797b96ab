"""Single-view calibration on real photos against a COLMAP model of the same photos.

COLMAP's model (read with pycolmap, not with sunlit's camera code) gives each view's rotation and focal
length; the world's up is the normal of the ground: the plane RANSAC finds among the model's points whose
normal is within 30 deg of the cameras' mean up (photographers hold cameras roughly upright), oriented
towards the cameras. Each photo is calibrated alone (`sunlit.geometry.vanishing.calibrate`, the EXIF focal
length as `sunlit calibrate` takes it, or the lines' own with ``--no-exif``); printed per view: the up's
error in degrees, the pitch and roll of both, the focal length's ratio to COLMAP's. Fills docs/benchmarks.md,
"Which axis is up: cameras looking down past 45°".

    python experiments/calibration_real.py PHOTOS --colmap SPARSE [--no-exif] [--json out.json]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def ground_normal(points: np.ndarray, cam_up: np.ndarray, centres: np.ndarray, iters: int = 4000,
                  tol: float | None = None, seed: int = 0) -> tuple[np.ndarray, float]:
    """RANSAC plane among ``points`` with the normal within 30 deg of ``cam_up``; returns the unit normal
    (pointing to the cameras' side) refined by least squares on the inliers, and the inlier fraction."""
    rng = np.random.default_rng(seed)
    span = np.ptp(points, axis=0).max()
    tol = 0.01 * span if tol is None else tol
    best, best_n = None, -1
    for _ in range(iters):
        a, b, c = points[rng.choice(len(points), 3, replace=False)]
        n = np.cross(b - a, c - a)
        if np.linalg.norm(n) < 1e-12:
            continue
        n /= np.linalg.norm(n)
        if abs(n @ cam_up) < np.cos(np.radians(30.0)):
            continue
        inl = np.abs((points - a) @ n) < tol
        if inl.sum() > best_n:
            best, best_n = inl, int(inl.sum())
    P = points[best]
    c = P.mean(axis=0)
    n = np.linalg.svd(P - c)[2][-1]
    if np.mean((centres - c) @ n) < 0:
        n = -n
    return n, best_n / len(points)


def main(argv=None) -> int:
    import pycolmap

    from sunlit.geometry.camera import K_from_fov
    from sunlit.geometry.directions import angular_error_deg
    from sunlit.geometry.vanishing import calibrate, roll_deg
    from sunlit.io.images import exif_fov_deg, read_ldr
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("photos", type=Path)
    ap.add_argument("--colmap", type=Path, required=True, help="a COLMAP sparse model of the photos")
    ap.add_argument("--no-exif", action="store_true", help="the focal length from the lines, not EXIF")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    rec = pycolmap.Reconstruction(str(a.colmap))
    pts = np.array([p.xyz for p in rec.points3D.values()])
    views = sorted(rec.images.values(), key=lambda im: im.name)
    Rs = [im.cam_from_world().rotation.matrix() for im in views]
    centres = np.array([im.projection_center() for im in views])
    cam_up = np.mean([R.T @ np.array([0.0, -1.0, 0.0]) for R in Rs], axis=0)
    cam_up /= np.linalg.norm(cam_up)
    n_world, frac = ground_normal(pts, cam_up, centres)
    rows = []
    for im, R in zip(views, Rs):
        cam = rec.cameras[im.camera_id]
        img = read_ldr(a.photos / im.name)
        h, w = img.shape[:2]
        K = None
        if not a.no_exif:
            fov = exif_fov_deg(a.photos / im.name)
            K = None if fov is None else K_from_fov(w, h, fov, axis="diagonal")
        cal = calibrate(img, K=K)
        up_true = R @ n_world
        f_colmap = float(cam.params[0]) * w / cam.width
        rows.append({"view": im.name, "up_error_deg": float(angular_error_deg(cal.up, up_true)),
                     "pitch_deg": float(np.degrees(np.arcsin(cal.up[2]))),
                     "pitch_true_deg": float(np.degrees(np.arcsin(up_true[2]))),
                     "roll_deg": roll_deg(cal.up), "roll_true_deg": roll_deg(up_true),
                     "focal_ratio": float(cal.camera.K[0, 0] / f_colmap), "segments": cal.segments,
                     "focal_source": "EXIF" if K is not None else cal.focal_source})
    print(f"ground plane: {frac:.0%} of {len(pts)} points, {angular_error_deg(n_world, cam_up):.1f} deg from the "
          "cameras' mean up")
    print("| view | up error | pitch (COLMAP) | roll (COLMAP) | focal / COLMAP's | segments |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['view']} | {r['up_error_deg']:.1f}° | {r['pitch_deg']:.1f}° ({r['pitch_true_deg']:.1f}°) | "
              f"{r['roll_deg']:.1f}° ({r['roll_true_deg']:.1f}°) | {r['focal_ratio']:.3f} | {r['segments']} |")
    e = np.array([r["up_error_deg"] for r in rows])
    print(f"median up error {np.median(e):.1f}°, within 5°: {np.mean(e < 5):.0%}, within 10°: {np.mean(e < 10):.0%}")
    if a.json:
        a.json.write_text(json.dumps({"ground_inliers": frac, "views": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
