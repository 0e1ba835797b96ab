"""``sunlit bench run``: score an insertion method on benchmark cases.

For every case the method gets a view of the scene folder holding only what
the mode allows (SPEC "Benchmark modes"), inserts the case's object at its
pixel, and is scored against the path-traced insertion:

- object SSIM / MSE inside the ground-truth object mask (SPEC metrics);
- shadow SSIM / MSE inside the region where the ground truth differs from
  the background photo by more than 2/255 in sRGB (object mask excluded,
  then dilated by 2 px so the penumbra counts);
- sun-direction angular error against lighting.json (0 by construction in
  ``given`` mode, where the direction is an input);
- seconds per stage, from the method's JSON record.

Results go to ``DIR/results/<method>-<mode>/``: per-case composites and
records, ``results.json``, ``results.csv``, ``results.md`` and
``contact_sheet.png`` (input | ground truth | result | error x4). ``DIR/results/
summary.md`` gathers every method and mode run so far in one table.
"""
from __future__ import annotations

import csv
import dataclasses
import io
import logging
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from sunlit.bench.metrics import masked_mse, masked_ssim
from sunlit.colour import linear_to_srgb
from sunlit.errors import InputFileError, ParameterError, SunlitError
from sunlit.geometry.directions import angular_error_deg
from sunlit.io.atomic import atomic_write_json, atomic_write_text, temporary
from sunlit.io.files import json_value, read_json
from sunlit.io.images import read_image, read_mask, write_image
from sunlit.parallel import map_in_processes

log = logging.getLogger(__name__)

# What each mode gives the method (SPEC "Benchmark modes").
MODE_FILES = {
    "given": None,   # everything
    "intrinsics": ("image.png", "image.exr", "camera.json", "depth.exr", "normal.exr",
                   "albedo.exr", "shading.exr"),
    "geometry": ("image.png", "image.exr", "camera.json", "depth.exr", "normal.exr"),
    "image": ("image.png", "image.exr"),
}
REQUIRED = ("scene/camera.json", "scene/lighting.json", "gt/insert.exr", "gt/mask.png", "gt/insert.json")


def methods() -> dict:
    from sunlit.pipelines import baselines, outdoor, projective
    return {"projective": projective.insert, "outdoor": outdoor.insert, "envmap": baselines.insert_envmap,
            "texture": baselines.insert_texture}


@dataclass
class Case:
    name: str
    path: Path
    insert: dict

    @property
    def scene(self) -> Path:
        return self.path / "scene"


def discover_cases(root) -> tuple[list, list]:
    """Cases under ``root`` and the problems of those that cannot be scored
    (missing file, mismatched sizes), each naming the case and the file."""
    root = Path(root)
    if not root.is_dir():
        raise InputFileError(f"{root}: not a benchmark folder")
    cases, problems = [], []
    for d in sorted(p for p in root.iterdir() if p.is_dir() and (p / "scene").is_dir()):
        missing = [f for f in REQUIRED if not (d / f).is_file()]
        if not any((d / "scene" / n).is_file() for n in ("image.png", "image.exr")):
            missing.append("scene/image.png|exr")
        if missing:
            problems.append(f"{d.name}: missing {', '.join(missing)}")
            continue
        try:
            info = json_value(read_json(d / "gt" / "insert.json", "insert.json"), "object", f"{d}/gt/insert.json")
            cam = json_value(read_json(d / "scene" / "camera.json", "camera.json"), "object",
                             f"{d}/scene/camera.json")
            mask = read_mask(d / "gt" / "mask.png")
            gt_shape = read_image(d / "gt" / "insert.exr", allow_nonfinite=False).shape[:2]
        except (SunlitError, ValueError, KeyError) as exc:
            problems.append(f"{d.name}: {exc}")
            continue
        size = (cam.get("height"), cam.get("width"))
        if mask.shape != size or gt_shape != size:
            problems.append(f"{d.name}: gt/mask.png {mask.shape[1]}x{mask.shape[0]} or gt/insert.exr "
                            f"{gt_shape[1]}x{gt_shape[0]} differs from camera.json {size[1]}x{size[0]}")
            continue
        cases.append(Case(d.name, d, info))
    return cases, problems


def mode_view(scene_dir: Path, mode: str, into: Path, extra: tuple = ()) -> Path:
    """A folder of links to the files ``mode`` lets the method see, and the ``extra``
    files (an ``--oracle-*`` diagnostic's truth)."""
    if mode not in MODE_FILES:
        raise ParameterError(f"--mode must be one of {', '.join(MODE_FILES)}, got {mode!r}")
    into.mkdir(parents=True, exist_ok=True)
    allowed = MODE_FILES[mode]
    for f in scene_dir.iterdir():
        if allowed is None or f.name in allowed or f.name in extra:
            (into / f.name).symlink_to(f.resolve())
    return into


def shadow_region(gt, photo, object_mask, threshold=2.0 / 255.0, dilate=2):
    """Where the ground-truth insertion visibly changes the background."""
    enc = lambda x: linear_to_srgb(np.clip(x, 0.0, 1.0))
    diff = np.abs(enc(gt) - enc(photo)).max(axis=2) > threshold
    diff &= object_mask < 0.5
    if dilate:
        k = np.ones((2 * dilate + 1, 2 * dilate + 1), np.uint8)
        diff = cv2.dilate(diff.astype(np.uint8), k) > 0
        diff &= object_mask < 0.5
    return diff


def score_case(case: Case, result_png: Path, record: dict) -> dict:
    gt = read_image(case.path / "gt" / "insert.exr")
    mask = read_mask(case.path / "gt" / "mask.png")
    photo = read_image(next(case.scene / n for n in ("image.exr", "image.png") if (case.scene / n).exists()))
    out = read_image(result_png)
    shadow = shadow_region(gt, photo, mask)
    lighting = read_json(case.scene / "lighting.json", "lighting.json")
    row = {"case": case.name, "object": case.insert.get("object_name", ""),
           "material": case.insert.get("material_kind", ""),
           "object_ssim": masked_ssim(out, gt, mask), "object_mse": masked_mse(out, gt, mask),
           "shadow_ssim": masked_ssim(out, gt, shadow), "shadow_mse": masked_mse(out, gt, shadow),
           "shadow_pixels": int(shadow.sum()),
           # no direct sun found (lit by the environment alone): the sun's error is the worst, 180 deg
           "sun_error_deg": (180.0 if record["sun_direction"] is None else
                             angular_error_deg(record["sun_direction"], lighting["sun_direction"])),
           "sun_error_initial_deg": (180.0 if record["sun_direction"] is None else
                                     angular_error_deg(record.get("sun_direction_initial") or record["sun_direction"],
                                                       lighting["sun_direction"]))}
    row["sun_source"] = sun_source_class(record.get("sun_direction_source", ""))
    probe = record.get("envmap_sun")
    if probe is not None:         # the sun a given envmap showed (bench make --probe-sun), against the truth
        row["probe_sun"] = probe["status"]
        if probe.get("removed"):
            row["probe_sun_error_deg"] = angular_error_deg(probe["direction"], lighting["sun_direction"])
    if "camera" in (record.get("photo_only") or {}).get("estimated", []):   # calibration vs the truth
        cam = read_json(case.scene / "camera.json", "camera.json")
        f_true = float(cam["K"][0][0])
        scale = record["working_size"][0] / float(cam["width"])
        row["focal_error_pct"] = 100 * abs(record["camera_K"][0][0] / scale - f_true) / f_true
        normal = read_image(case.scene / "normal.exr", allow_nonfinite=True)
        col, row_ = case.insert["pixel"]
        row["plane_normal_error_deg"] = angular_error_deg(record["plane_normal"], normal[row_, col, :3])
    if record.get("shading_fit_direction") is not None:   # the closed-form alternative, for comparison
        row["sun_error_shading_fit_deg"] = angular_error_deg(record["shading_fit_direction"],
                                                             lighting["sun_direction"])
    for stage, sec in record.get("timings", {}).items():
        row[f"t_{stage}"] = sec
    row["t_total"] = sum(record.get("timings", {}).values())
    return row


def sun_source_class(source: str) -> str:
    """The estimator that gave the initial sun direction, in a few words."""
    for prefix, name in (("lighting.json", "given"), ("--sun-dir", "given"), ("envmap", "envmap"),
                         ("visibility", "visibility search"), ("shading fit +", "shading + edge plane"),
                         ("shading fit", "shading fit"), ("shadow-edge plane", "edge plane + prior"),
                         ("occluder projection", "occluder projection"), ("opening", "opening out of view"),
                         ("the visible sky alone", "the sky alone")):
        if source.startswith(prefix):
            return name
    return source or "unknown"


def _sun_stats(err) -> dict:
    err = np.asarray(err, float)
    if not err.size:
        return {k: float("nan") for k in ("mean", "median", "below_10", "below_20")}
    return {"mean": float(err.mean()), "median": float(np.median(err)),
            "below_10": float(100 * np.mean(err < 10)), "below_20": float(100 * np.mean(err < 20))}


def _material(info):
    from sunlit.scene import Material
    return Material(**info["material"]) if info.get("material") else None


def true_camera_height(case: Case) -> float:
    """The camera's distance to the plane at the insertion pixel, from the
    case's true depth and normal: the ``--oracle-scale`` diagnostic gives it to
    a photo-only run as ``--camera-height``, separating the metric-scale error
    (which no single photo determines) from the rest."""
    from sunlit.geometry.camera import Camera
    cam = Camera.from_json(read_json(case.scene / "camera.json", "camera.json"))
    depth = read_image(case.scene / "depth.exr", allow_nonfinite=True)[..., 0]
    normal = read_image(case.scene / "normal.exr", allow_nonfinite=True)
    col, row = case.insert["pixel"]
    P = cam.unproject(np.array([col + 0.5, row + 0.5]), float(depth[row, col]))
    return float(abs(np.dot(normal[row, col, :3], P)))


def user_height_refs(case: Case, n_refs: int = 2) -> tuple | None:
    """``--height-refs`` as a user would click them on the case's photo, from its true maps: points on
    vertical surfaces (walls, furniture sides; |n . up| < 0.1) 0.5-2.2 m above the floor whose foot
    straight below is a visible floor pixel (the true depth there within 1% of the foot's), the
    ``n_refs`` tallest at least a tenth of the width apart; endpoints rounded to pixels (SPEC:
    integers are pixel centres), heights to the centimetre (a tape measure). None when none is found."""
    from sunlit.io.scene_folder import load_scene_folder
    sf = load_scene_folder(case.scene)
    cam, d, nrm = sf.camera, sf.depth, sf.normal
    col, row = case.insert["pixel"]
    up = nrm[row, col, :3].astype(np.float64)
    up /= np.linalg.norm(up)
    h = true_camera_height(case)
    ok = np.isfinite(d) & (d > 0)
    rows, cols = np.nonzero(ok & (np.abs(nrm[..., :3] @ up) < 0.1))
    if rows.size == 0:
        return None
    P = cam.unproject(np.stack([cols + 0.5, rows + 0.5], 1), d[rows, cols])
    z = P @ up + h                                  # height above the floor
    F = P - z[:, None] * up
    q = cam.project(F)
    inside = (z > 0.5) & (z < 2.2) & np.all(np.isfinite(q), axis=1) & (q[:, 0] >= 0) & (q[:, 0] < cam.width) \
        & (q[:, 1] >= 0) & (q[:, 1] < cam.height) & (F[:, 2] > 0)
    qi = np.floor(np.where(inside[:, None], q, 0)).astype(int)
    seen = inside & ok[qi[:, 1], qi[:, 0]] & (np.abs(d[qi[:, 1], qi[:, 0]] - F[:, 2]) < 0.01 * F[:, 2]) \
        & (nrm[qi[:, 1], qi[:, 0], :3] @ up > 0.95)
    refs, used = [], []
    for i in np.argsort(-np.where(seen, z, -1)):
        if not seen[i] or len(refs) == n_refs:
            break
        if all(abs(cols[i] - u) > 0.1 * cam.width for u in used):
            refs.append((float(qi[i, 0]), float(qi[i, 1]), float(cols[i]), float(rows[i]), round(float(z[i]), 2)))
            used.append(cols[i])
    return tuple(refs) or None


def user_sun_lines(case: Case) -> tuple:
    """``--sun-lines`` as a user would draw them on the case's photo: a 1.5 m
    vertical pole at the insertion point and its shadow from the true sun,
    endpoints rounded to pixel centres (:func:`sunlit.bench.outdoor.pole_lines`)."""
    from sunlit.bench.outdoor import pole_lines
    from sunlit.geometry.plane import plane_from_depth_normal
    from sunlit.io.scene_folder import load_scene_folder
    sf = load_scene_folder(case.scene)
    col, row = case.insert["pixel"]
    plane = plane_from_depth_normal(sf.camera, sf.depth, sf.normal, col, row)
    return pole_lines(sf.camera, plane, np.asarray(sf.lighting["sun_direction"]))


def indoor_sun_lines(case: Case, n_pairs: int = 2, walls_only: bool = False) -> tuple | None:
    """Indoor ``--sun-lines`` (projective: a point on an occluder, then its shadow's point) as a user
    would click them, from the case's true maps and sun: points in the sun (``shading_sun`` above a
    tenth of its 99th percentile) off the insertion plane whose shadow along the true sun falls on a
    visible pixel of the plane that is in shadow, both where the depth is smooth (the inverse depth's
    second differences in a 3 x 3 window below 1% of it: zero on a plane);
    the ``n_pairs`` longest in the image, endpoints rounded to pixels (SPEC: integers are pixel
    centres). ``walls_only``: occluder points on large vertical surfaces only (a window's frame in its
    wall), which a photo-only layout has depth for. None when no pair is found."""
    from sunlit.geometry.plane import plane_from_depth_normal, surface_plane
    from sunlit.io.scene_folder import load_scene_folder
    sf = load_scene_folder(case.scene)
    if sf.shading_sun is None or "sun_direction" not in sf.lighting:
        return None
    cam, d, nrm = sf.camera, sf.depth, sf.normal
    v = np.asarray(sf.lighting["sun_direction"], np.float64)
    col, row = case.insert["pixel"]
    plane, floor = surface_plane(cam, d, plane_from_depth_normal(cam, d, nrm, col, row), nrm)
    ok = np.isfinite(d) & (d > 0)
    # on a plane the inverse depth is affine in the pixel coordinates: its second differences vanish
    w = np.where(ok, 1.0 / np.where(ok, d, 1.0), np.nan)
    pad = np.pad(w, 1, mode="edge")
    h_, w_ = d.shape
    lap = (np.abs(pad[1:-1, :-2] + pad[1:-1, 2:] - 2 * w) + np.abs(pad[:-2, 1:-1] + pad[2:, 1:-1] - 2 * w)
           + np.abs(pad[:-2, :-2] + pad[2:, 2:] - 2 * w) + np.abs(pad[:-2, 2:] + pad[2:, :-2] - 2 * w))
    with np.errstate(invalid="ignore"):
        smooth = ok & (lap < 0.01 * w)
    Ysun = sf.shading_sun[..., :3].mean(axis=2)
    lit = Ysun > 0.1 * np.percentile(Ysun[ok], 99)
    cand = smooth & lit & ~floor
    if walls_only:
        vertical = np.abs(nrm[..., :3] @ plane.normal) < 0.2
        cand &= vertical & (d > 0)
        big = np.zeros_like(cand)
        for r, c in zip(*np.nonzero(cand[::8, ::8])):
            if not big[8 * r, 8 * c]:
                _, m = surface_plane(cam, d, plane_from_depth_normal(cam, d, nrm, 8 * c, 8 * r), nrm)
                if m.mean() > 0.03:
                    big |= m
        cand &= big
    rows, cols = np.nonzero(cand)
    if rows.size == 0:
        return None
    X = cam.unproject(np.stack([cols + 0.5, rows + 0.5], 1), d[rows, cols])
    t = plane.signed_distance(X) / float(v @ plane.normal)
    Xs = X - t[:, None] * v
    q = cam.project(Xs)
    keep = (t > 0) & np.all(np.isfinite(q), axis=1) & (q[:, 0] >= 0) & (q[:, 0] < cam.width) \
        & (q[:, 1] >= 0) & (q[:, 1] < cam.height)
    X, q = X[keep], q[keep]
    p0 = np.stack([cols[keep], rows[keep]], 1)
    qi = np.floor(q).astype(int)
    good = floor[qi[:, 1], qi[:, 0]] & smooth[qi[:, 1], qi[:, 0]] & ~lit[qi[:, 1], qi[:, 0]]
    if not good.any():
        return None
    p0, qi = p0[good], qi[good]
    length = np.linalg.norm(qi - p0, axis=1)
    lines, used = [], []
    for i in np.argsort(-length):
        if len(lines) == n_pairs:
            break
        if all(np.linalg.norm(p0[i] - u) > 0.05 * cam.width for u in used):
            lines.append((float(p0[i, 0]), float(p0[i, 1]), float(qi[i, 0]), float(qi[i, 1])))
            used.append(p0[i])
    # in the photo's pixels (the case's camera is the photo's)
    return tuple(lines)


def oracle_view_files(options: dict) -> tuple:
    """The true files the ``--oracle-envmap`` and ``--oracle-strength`` diagnostics add to a mode's
    view (popped from ``options``): envmap.exr (the environment's shape), shading_env.exr (its
    strength: the envmap is calibrated to it near the object), shading_sun.exr (the sun's: the
    sunlight map's direct shading)."""
    files = ("envmap.exr",) if options.pop("oracle_envmap", False) else ()
    strength = options.pop("oracle_strength", "none")
    files += ("shading_env.exr",) if strength in ("env", "both") else ()
    files += ("shading_sun.exr",) if strength in ("sun", "both") else ()
    return files


def run_case(case: Case, method: str, mode: str, out_dir: Path, samples: int, threads: int = 0,
             options: dict | None = None) -> dict:
    """Insert and score one case; a result already in ``out_dir`` made with the
    same method and samples is scored again without re-rendering."""
    from sunlit.options import InsertRequest, PlacementOptions, RenderOptions
    done = out_dir / f"{case.name}.json"
    if done.exists() and (out_dir / f"{case.name}.png").exists():
        record = read_json(done, "result record")
        if record.get("method") == method and record.get("samples") == samples:
            return score_case(case, out_dir / f"{case.name}.png", record)
    fn = methods()[method]
    options = dict(options or {})
    if options.pop("oracle_scale", False):
        options["camera_height"] = true_camera_height(case)
    if options.pop("user_height_refs", False):
        options["height_refs"] = user_height_refs(case)
    oracle_files = oracle_view_files(options)
    if options.pop("oracle_sun", False):
        options["sun_dir"] = tuple(read_json(case.scene / "lighting.json", "lighting.json")["sun_direction"])
    indoor_lines = None
    if options.pop("user_sun_lines", False):
        if method == "projective":      # indoors: occluder point -> its shadow's point, through the depth
            indoor_lines = indoor_sun_lines(case, walls_only=mode == "image") or None
        else:
            options["sun_lines"] = user_sun_lines(case)
    with tempfile.TemporaryDirectory(prefix="sunlit-bench-") as td, temporary(td):
        view = mode_view(case.scene, mode, Path(td) / "scene", extra=oracle_files)
        mesh = (case.path / "gt" / case.insert["object"]).resolve()
        placement = PlacementOptions(mesh=mesh, at=tuple(case.insert["pixel"]), height=case.insert["height"],
                                     up_axis=case.insert.get("up", "y"),
                                     rotate_deg=case.insert.get("rotate_deg", 0.0), material=_material(case.insert))
        req = InsertRequest(placement, output=out_dir / f"{case.name}.png", scene_dir=view,
                            render=RenderOptions(samples=samples, threads=threads)).replace(**options)
        if indoor_lines is not None:
            req = dataclasses.replace(req, estimation=dataclasses.replace(req.estimation, sun_lines=indoor_lines))
        record = fn(req)
    return score_case(case, out_dir / f"{case.name}.png", record)


def summarise(rows: list) -> dict:
    def mean(key, sel=None):
        vals = [r[key] for r in rows if (sel is None or sel(r)) and np.isfinite(r.get(key, np.nan))]
        return float(np.mean(vals)) if vals else float("nan")
    sun = np.array([r["sun_error_deg"] for r in rows]) if rows else np.zeros(0)
    out = {"cases": len(rows), "object_ssim": mean("object_ssim"), "object_mse": mean("object_mse"),
           "shadow_ssim": mean("shadow_ssim"), "shadow_mse": mean("shadow_mse"),
           "sun_mean_deg": float(sun.mean()) if sun.size else float("nan"),
           "sun_median_deg": float(np.median(sun)) if sun.size else float("nan"),
           "sun_pct_below_10": float(100 * np.mean(sun < 10)) if sun.size else float("nan"),
           "sun_pct_below_20": float(100 * np.mean(sun < 20)) if sun.size else float("nan"),
           "seconds_per_case": mean("t_total")}
    init = _sun_stats([r["sun_error_initial_deg"] for r in rows])
    out.update({f"sun_initial_{k}": v for k, v in init.items()})
    fit = [r["sun_error_shading_fit_deg"] for r in rows if "sun_error_shading_fit_deg" in r]
    if fit:
        out.update({f"sun_shading_fit_{k}": v for k, v in _sun_stats(fit).items()},
                   sun_shading_fit_cases=len(fit))
    good = [r["object_ssim"] for r in rows if r["sun_error_deg"] < 10]
    bad = [r["object_ssim"] for r in rows if r["sun_error_deg"] >= 10]
    out["object_ssim_sun_below_10"] = float(np.mean(good)) if good else float("nan")
    out["object_ssim_sun_above_10"] = float(np.mean(bad)) if bad else float("nan")
    out["cases_sun_below_10"] = len(good)
    for key in ("focal_error_pct", "plane_normal_error_deg"):
        vals = [r[key] for r in rows if key in r]
        if vals:
            out[f"{key}_median"] = float(np.median(vals))
    out["by_sun_source"] = {}
    for src in sorted({r.get("sun_source", "unknown") for r in rows}):
        sel = [r for r in rows if r.get("sun_source", "unknown") == src]
        out["by_sun_source"][src] = {"cases": len(sel),
                                     "final": _sun_stats([r["sun_error_deg"] for r in sel]),
                                     "initial": _sun_stats([r["sun_error_initial_deg"] for r in sel]),
                                     "object_ssim": float(np.mean([r["object_ssim"] for r in sel]))}
    out["by_material"] = {m: {"cases": sum(r["material"] == m for r in rows),
                              "object_ssim": mean("object_ssim", lambda r, m=m: r["material"] == m),
                              "object_mse": mean("object_mse", lambda r, m=m: r["material"] == m)}
                          for m in sorted({r["material"] for r in rows})}
    stages = sorted({k for r in rows for k in r if k.startswith("t_") and k != "t_total"})
    out["seconds_per_stage"] = {k[2:]: mean(k) for k in stages}
    probe = [r["probe_sun_error_deg"] for r in rows if "probe_sun_error_deg" in r]
    if any("probe_sun" in r for r in rows):     # given envmaps: the sun each showed and lost
        out["probe_sun"] = {"cases": sum("probe_sun" in r for r in rows), "removed": len(probe),
                            "error_median_deg": float(np.median(probe)) if probe else float("nan"),
                            "error_max_deg": float(np.max(probe)) if probe else float("nan")}
    return out


def contact_sheet(cases, out_dir: Path, path: Path, max_rows=12, width=256):
    """input | ground truth | result | |error| x 4, one row per case."""
    rows = []
    for case in cases[:max_rows]:
        photo = read_image(next(case.scene / n for n in ("image.exr", "image.png") if (case.scene / n).exists()))
        gt = read_image(case.path / "gt" / "insert.exr")
        res_file = out_dir / f"{case.name}.png"
        if not res_file.exists():
            continue
        res = read_image(res_file)
        enc = lambda x: linear_to_srgb(np.clip(x, 0, 1))
        err = np.clip(4 * np.abs(enc(res) - enc(gt)), 0, 1)
        h = int(round(photo.shape[0] * width / photo.shape[1]))
        tiles = [cv2.resize(enc(x), (width, h), interpolation=cv2.INTER_AREA) for x in (photo, gt, res)]
        tiles.append(cv2.resize(err, (width, h), interpolation=cv2.INTER_AREA))
        rows.append(np.concatenate(tiles, axis=1))
    if rows:
        from sunlit.colour import srgb_to_linear
        write_image(path, srgb_to_linear(np.concatenate(rows, axis=0)))


def _fmt(x, nd=3):
    return "—" if x is None or (isinstance(x, float) and not np.isfinite(x)) else f"{x:.{nd}f}"


def write_tables(root: Path, out_dir: Path, method: str, mode: str, rows: list, summary: dict,
                 run: dict | None = None):
    atomic_write_json(out_dir / "results.json", {"method": method, "mode": mode,
                                                 "summary": summary, "cases": rows,
                                                 **({"run": run} if run is not None else {})})
    keys = sorted({k for r in rows for k in r}, key=lambda k: (k.startswith("t_"), k))
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=keys)
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(out_dir / "results.csv", buf.getvalue())
    md = [f"# {method} — {mode} mode ({summary['cases']} cases)", "",
          "| object SSIM | object MSE | shadow SSIM | shadow MSE | sun mean | sun median | <10° | <20° | s/case |",
          "|---|---|---|---|---|---|---|---|---|",
          f"| {_fmt(summary['object_ssim'])} | {_fmt(summary['object_mse'], 4)} | {_fmt(summary['shadow_ssim'])} "
          f"| {_fmt(summary['shadow_mse'], 4)} | {_fmt(summary['sun_mean_deg'], 1)}° "
          f"| {_fmt(summary['sun_median_deg'], 1)}° "
          f"| {_fmt(summary['sun_pct_below_10'], 0)}% | {_fmt(summary['sun_pct_below_20'], 0)}% "
          f"| {_fmt(summary['seconds_per_case'], 1)} |", "", "| material | cases | object SSIM | object MSE |",
          "|---|---|---|---|"]
    md += [f"| {m} | {v['cases']} | {_fmt(v['object_ssim'])} | {_fmt(v['object_mse'], 4)} |"
           for m, v in summary["by_material"].items()]
    if summary.get("cases_sun_below_10") and summary["cases_sun_below_10"] < summary["cases"]:
        md += ["", f"Object SSIM {_fmt(summary['object_ssim_sun_below_10'])} on the "
                   f"{summary['cases_sun_below_10']} cases with the sun within 10°, "
                   f"{_fmt(summary['object_ssim_sun_above_10'])} on the rest."]
    if "probe_sun" in summary:
        p = summary["probe_sun"]
        md += ["", f"The given envmaps' sun: taken out of {p['removed']} of {p['cases']}, its direction "
                   f"{_fmt(p['error_median_deg'], 2)}° from the truth (median; max {_fmt(p['error_max_deg'], 2)}°)."]
    if "focal_error_pct_median" in summary:
        md += ["", f"Photo-only calibration: focal length error median "
                   f"{_fmt(summary['focal_error_pct_median'], 1)}%, plane (floor) normal error median "
                   f"{_fmt(summary['plane_normal_error_deg_median'], 2)}°."]
    md += ["", "Sun direction by the estimator that gave the initial direction "
           "(final / initial = without the shadow-edge refinement):", "",
           "| initial from | cases | median | mean | <10° | <20° | median initial | <10° initial | "
           "<20° initial | object SSIM |", "|---|---|---|---|---|---|---|---|---|---|"]
    for src, v in summary.get("by_sun_source", {}).items():
        f, i = v["final"], v["initial"]
        md.append(f"| {src} | {v['cases']} | {_fmt(f['median'], 1)}° | {_fmt(f['mean'], 1)}° "
                  f"| {_fmt(f['below_10'], 0)}% | {_fmt(f['below_20'], 0)}% | {_fmt(i['median'], 1)}° "
                  f"| {_fmt(i['below_10'], 0)}% | {_fmt(i['below_20'], 0)}% | {_fmt(v['object_ssim'])} |")
    md.append(f"| all | {summary['cases']} | {_fmt(summary['sun_median_deg'], 1)}° "
              f"| {_fmt(summary['sun_mean_deg'], 1)}° | {_fmt(summary['sun_pct_below_10'], 0)}% "
              f"| {_fmt(summary['sun_pct_below_20'], 0)}% | {_fmt(summary['sun_initial_median'], 1)}° "
              f"| {_fmt(summary['sun_initial_below_10'], 0)}% | {_fmt(summary['sun_initial_below_20'], 0)}% "
              f"| {_fmt(summary['object_ssim'])} |")
    if "sun_shading_fit_median" in summary:
        md += ["", f"The closed-form shading fit alone (directional light + ambient per normal "
                   f"cluster), on the {summary['sun_shading_fit_cases']} cases where it ran: median "
                   f"{_fmt(summary['sun_shading_fit_median'], 1)}°, mean {_fmt(summary['sun_shading_fit_mean'], 1)}°, "
                   f"{_fmt(summary['sun_shading_fit_below_10'], 0)}% < 10°, "
                   f"{_fmt(summary['sun_shading_fit_below_20'], 0)}% < 20°."]
    atomic_write_text(out_dir / "results.md", "\n".join(md) + "\n")
    write_summary(root / "results")


def write_summary(results_dir: Path):
    """One table over every method and mode run so far."""
    runs = []
    for f in sorted(results_dir.glob("*/results.json")):
        data = read_json(f, "results file")
        runs.append((data["method"], data["mode"], data["summary"]))
    mats = sorted({m for _, _, s in runs for m in s["by_material"]})
    head = ("| method | mode | cases | object SSIM | object MSE | shadow SSIM | shadow MSE | sun median | s/case | "
            + " | ".join(f"SSIM {m}" for m in mats) + " |")
    lines = ["# Benchmark summary", "", head, "|" + "---|" * (9 + len(mats))]
    for method, mode, s in runs:
        lines.append(f"| {method} | {mode} | {s['cases']} | {_fmt(s['object_ssim'])} | {_fmt(s['object_mse'], 4)} "
                     f"| {_fmt(s['shadow_ssim'])} | {_fmt(s['shadow_mse'], 4)} | {_fmt(s['sun_median_deg'], 1)}° "
                     f"| {_fmt(s['seconds_per_case'], 1)} | "
                     + " | ".join(_fmt(s["by_material"].get(m, {}).get("object_ssim")) for m in mats) + " |")
    atomic_write_text(results_dir / "summary.md", "\n".join(lines) + "\n")


def _run_case_safely(args):
    case, method, mode, out_dir, samples, threads, options = args
    try:
        return run_case(case, method, mode, out_dir, samples, threads, options), None
    except SunlitError as exc:   # the method cannot run on this input: reported, not scored
        return None, f"{case.name}: {exc}"


def run_benchmark(root, method: str, mode: str = "given", samples: int = 32, limit: int | None = None,
                  jobs: int = 1, fresh: bool = False, progress: bool = True,
                  options: dict | None = None, tag: str | None = None, run: dict | None = None,
                  probe: bool = True) -> dict:
    """Score ``method`` in ``mode`` on every case of ``root``; ``rich-intrinsics`` on multiview cases
    (:mod:`sunlit.bench.multiview_run`, ``probe``: with the case's light probe and sun direction). ``jobs`` > 1 runs
    cases in parallel processes, splitting the cores between them. Results of
    an earlier run with the same samples are reused unless ``fresh``.
    ``options`` are extra InsertRequest fields (an ablation); ``tag`` names
    the run's folder ``METHOD-MODE-TAG`` so it does not overwrite the default. ``run``: the run's
    record (:func:`sunlit.io.run_record.run_record`), kept in results.json with the cases' scene
    files as its inputs."""
    root = Path(root)
    if method == "rich-intrinsics":
        from sunlit.bench.multiview_run import run_multiview_benchmark
        return run_multiview_benchmark(root, probe=probe, limit=limit, progress=progress, run=run)
    if method not in methods():
        raise ParameterError(f"--method must be one of {', '.join(methods())}, got {method!r}")
    if mode not in MODE_FILES:
        raise ParameterError(f"--mode must be one of {', '.join(MODE_FILES)}, got {mode!r}")
    cases, problems = discover_cases(root)
    for p in problems:
        log.info("skipping %s", p)
    if not cases:
        raise InputFileError(f"{root}: no benchmark cases to score (make some with `sunlit bench make`)")
    cases = cases[:limit] if limit else cases
    if jobs < 1:
        raise ParameterError(f"--jobs must be at least 1, got {jobs}")
    out_dir = root / "results" / (f"{method}-{mode}" + (f"-{tag}" if tag else ""))
    if fresh:
        shutil.rmtree(out_dir, ignore_errors=True)
    created = not out_dir.exists()
    out_dir.mkdir(parents=True, exist_ok=True)
    from tqdm import tqdm
    rows, failures = [], []
    t0 = time.perf_counter()
    threads = 0 if jobs == 1 else max(1, (os.cpu_count() or 1) // jobs)
    work = [(c, method, mode, out_dir, samples, threads, options) for c in cases]
    bar = tqdm(total=len(cases), desc=f"bench run {method}/{mode}", unit="case", disable=not progress)
    results = map(_run_case_safely, work) if jobs == 1 else map_in_processes(_run_case_safely, work, jobs)
    for row, failure in results:
        bar.update(1)
        if row is not None:
            rows.append(row)
        else:
            failures.append(failure)
            log.info("%s/%s failed on %s", method, mode, failure)
    bar.close()
    if not rows:       # nothing scored: no table that looks like a result
        if created:
            shutil.rmtree(out_dir, ignore_errors=True)
        raise InputFileError(f"{root}: no case could be scored with --method {method} --mode {mode} "
                             f"({len(failures)} failed; the first: {failures[0] if failures else 'none'})")
    rows.sort(key=lambda r: r["case"])
    summary = summarise(rows)
    summary.update(failed=failures, skipped=problems, wall_s=time.perf_counter() - t0, samples=samples)
    if run is not None:
        from sunlit.io.run_record import inputs_json
        run = {**run, "inputs": inputs_json([("scene", c.scene) for c in cases])}
    write_tables(root, out_dir, method + (f" ({tag})" if tag else ""), mode, rows, summary, run)
    contact_sheet(cases, out_dir, out_dir / "contact_sheet.png")
    return {"results": str(out_dir), **{k: v for k, v in summary.items() if k != "by_material"},
            **({"run": run} if run is not None else {})}
