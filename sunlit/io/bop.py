"""A BOP dataset on disk (the BOP toolkit's ``docs/bop_datasets_format.md``) and its COCO twin.

Layout written by ``sunlit dataset make``::

    dataset/
      dataset.json                       the recipe (what made it; a resumed run must match)
      camera.json                        cx, cy, fx, fy, width, height, depth_scale (the first frame's)
      models/obj_{id:06d}.ply            the models in millimetres, models_info.json
      models/models_rendered.json        what the renderer imported of each (vertices, triangles, bounds)
      train_pbr/{chunk:06d}/
        rgb/{im:06d}.png                 the composite
        depth/{im:06d}.png               uint16, depth_mm / depth_scale, 0 = no surface
        mask/{im:06d}_{gt:06d}.png       the object's full silhouette (0/255)
        mask_visib/{im:06d}_{gt:06d}.png its visible part
        scene_camera.json                {im: {cam_K, depth_scale, cam_R_w2c, cam_t_w2c (mm)}}
        scene_gt.json                    {im: [{cam_R_m2c, cam_t_m2c (mm), obj_id}]}
        scene_gt_info.json               {im: [{bbox_obj, bbox_visib, px_count_all, px_count_valid,
                                                px_count_visib, visib_fract}]}
        scene_gt_coco.json               COCO instances (pycocotools' RLE of mask_visib)
        frames/{im:06d}.json             one frame's record (the resume marker; gathered above)

Rotations are row-major 9 numbers, boxes ``[x, y, w, h]`` in whole pixels of the
mask (``[-1, -1, 0, 0]`` when empty), as the toolkit's loaders expect. ``sunlit dataset
check`` is :mod:`sunlit.io.bop_check`, ``sunlit dataset show`` :mod:`sunlit.io.bop_sheet`.

Pixel coordinates: BOP (bop_toolkit, BlenderProc) follows OpenCV, integer coordinates are
pixel *centres* (a centred camera has ``cx = (W - 1) / 2``); sunlit's K (docs/SPEC.md) puts
pixel (col, row)'s centre at (col + 0.5, row + 0.5). So ``cam_K`` (and camera.json's cx, cy)
is SPEC's K with 0.5 subtracted from cx and cy (:func:`bop_K`), and a dataset read back
gives SPEC cameras (:func:`spec_K`; :func:`read_scene_camera`'s ``K``).
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from sunlit.errors import InputFileError
from sunlit.geometry.mesh import vertex_normals
from sunlit.io.atomic import atomic_output, atomic_write_json
from sunlit.io.files import json_field, json_numbers, json_value, optional_input, read_json

DEPTH_SCALE = 1.0          # depth PNG unit: 1 mm (depths to 65 m)


def chunk_dir(root, chunk: int) -> Path:
    return Path(root) / "train_pbr" / f"{chunk:06d}"


def frame_paths(root, chunk: int, im: int) -> dict:
    """One image's composite, depth and record (the resume marker) files."""
    d = chunk_dir(root, chunk)
    return {"rgb": d / "rgb" / f"{im:06d}.png", "depth": d / "depth" / f"{im:06d}.png",
            "record": d / "frames" / f"{im:06d}.json"}


def mask_bbox(mask) -> list:
    """``[x, y, w, h]`` of the mask's pixels, ``[-1, -1, 0, 0]`` when empty."""
    ys, xs = np.nonzero(mask)
    if not len(xs):
        return [-1, -1, 0, 0]
    return [int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)]


#: SPEC's continuous image coordinate of a BOP (OpenCV) integer pixel coordinate: + 0.5
BOP_TO_SPEC_PX = 0.5


def bop_K(K) -> np.ndarray:
    """BOP's ``cam_K`` of a SPEC K: cx, cy minus 0.5 (module docstring)."""
    K = np.array(K, np.float64).reshape(3, 3)
    K[0, 2] -= BOP_TO_SPEC_PX
    K[1, 2] -= BOP_TO_SPEC_PX
    return K


def spec_K(cam_K) -> np.ndarray:
    """SPEC's K of a BOP ``cam_K``: cx, cy plus 0.5 (module docstring)."""
    K = np.array(cam_K, np.float64).reshape(3, 3)
    K[0, 2] += BOP_TO_SPEC_PX
    K[1, 2] += BOP_TO_SPEC_PX
    return K


def coco_rle(mask) -> dict:
    """COCO's RLE of a mask as pycocotools encodes it (column-major run lengths, compressed
    to its ``counts`` string): ``{"size": [h, w], "counts": str}``."""
    from pycocotools import mask as coco_mask
    rle = coco_mask.encode(np.asfortranarray(np.asarray(mask, np.uint8)))
    return {"size": [int(v) for v in rle["size"]], "counts": rle["counts"].decode("ascii")}


def rle_matches(seg, mask) -> bool:
    """Whether the COCO segmentation ``seg`` is the RLE of ``mask``: pycocotools' compressed
    string (ours, bop_toolkit's), or an uncompressed list of counts (BlenderProc's), compared
    with the mask's own encoding. A damaged or foreign one is not; nothing of ``seg`` reaches
    pycocotools' C decoder unchecked (its size, and a list's counts, are checked first; a
    string is only compared)."""
    h, w = mask.shape[:2]
    if not isinstance(seg, dict) or seg.get("size") != [h, w]:
        return False
    counts, want = seg.get("counts"), coco_rle(mask)["counts"]
    if isinstance(counts, str):
        return counts == want
    if not isinstance(counts, list) or not all(isinstance(c, int) and not isinstance(c, bool) and 0 <= c <= h * w
                                               for c in counts) or sum(counts) != h * w:
        return False
    from pycocotools import mask as coco_mask
    return coco_mask.frPyObjects({"size": [h, w], "counts": counts}, h, w)["counts"].decode("ascii") == want


def write_depth_png(path, depth) -> Path:
    """A uint16 depth PNG (BOP: depth_mm / depth_scale), written atomically. The rgb and
    mask PNGs are :func:`sunlit.io.images.write_picture` and ``write_mask_png``'s."""
    d = np.asarray(depth)
    if d.dtype != np.uint16 or d.ndim != 2:
        raise ValueError("a BOP depth image is a 2-D uint16 array")
    with atomic_output(path) as tmp:
        cv2.imwrite(str(tmp), np.ascontiguousarray(d))
    return Path(path)


def read_png(path, what: str) -> np.ndarray:
    """A BOP image's samples as stored (RGB order), through the checked reader (a FIFO, a
    damaged or hostile header, another format are refused: :func:`sunlit.io.images.read_png_codes`)."""
    from sunlit.io.images import read_png_codes
    if optional_input(path) is None:
        raise InputFileError(f"{path}: missing ({what} PNG)")
    return read_png_codes(path, f"BOP {what}")


def write_ply_mm(path, vertices_mm, faces) -> Path:
    """A model as BOP keeps it: ASCII PLY, vertices in millimetres (with normals)."""
    V = np.asarray(vertices_mm, np.float64)
    F = np.asarray(faces, np.int64)
    n = vertex_normals(V, F)
    lines = ["ply", "format ascii 1.0", f"element vertex {len(V)}", "property float x", "property float y",
             "property float z", "property float nx", "property float ny", "property float nz",
             f"element face {len(F)}", "property list uchar int vertex_indices", "end_header"]
    lines += ["%.6f %.6f %.6f %.6f %.6f %.6f" % (*v, *m) for v, m in zip(V, n)]
    lines += ["3 %d %d %d" % tuple(f) for f in F]
    with atomic_output(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return Path(path)


def models_info(vertices_mm) -> dict:
    """models_info.json's entry: diameter (largest vertex distance), min and size per axis (mm)."""
    from scipy.spatial import ConvexHull
    V = np.asarray(vertices_mm, np.float64)
    try:
        H = V[ConvexHull(V).vertices]
    except Exception:                       # flat or degenerate: all vertices
        H = V
    H = H[:2000]
    d = float(np.sqrt(((H[:, None] - H[None]) ** 2).sum(-1)).max())
    lo, hi = V.min(axis=0), V.max(axis=0)
    return {"diameter": d, "min_x": float(lo[0]), "min_y": float(lo[1]), "min_z": float(lo[2]),
            "size_x": float(hi[0] - lo[0]), "size_y": float(hi[1] - lo[1]), "size_z": float(hi[2] - lo[2])}


def write_models(root, models) -> None:
    """``models/obj_{id:06d}.ply`` (millimetres; one that exists is kept) and ``models_info.json``
    of the object library's ``models`` (vertices in metres)."""
    info = {}
    for m in models:
        Vmm = m.vertices * 1000.0
        path = Path(root) / "models" / f"obj_{m.obj_id:06d}.ply"
        if not path.exists():
            write_ply_mm(path, Vmm, m.faces)
        info[str(m.obj_id)] = models_info(Vmm)
    atomic_write_json(Path(root) / "models" / "models_info.json", info)


def read_json_file(path, what: str):
    """A BOP JSON file through the bounded reader (:func:`sunlit.io.files.read_json`)."""
    if optional_input(path) is None:
        raise InputFileError(f"{path}: missing ({what})")
    return read_json(path, f"BOP {what} file")


def _per_image(path, what: str) -> dict:
    """A BOP file keyed by image id (``"0"``, ``"1"``...): the keys checked."""
    data = json_value(read_json_file(path, what), "object", str(path))
    for key in data:
        if not (isinstance(key, str) and key.isdigit() and len(key) < 10):
            raise InputFileError(f"{path}: key {key[:20]!r} is not an image id; BOP keys its {what} by image number")
    return data


def read_scene_camera(path) -> dict:
    """scene_camera.json: per image ``cam_K`` (3x3, as in the file: BOP's pixel centres),
    ``K`` (the same camera in SPEC's convention, :func:`spec_K`: what sunlit's geometry takes),
    ``depth_scale`` (> 0) and, when there, ``cam_R_w2c`` (3x3) and ``cam_t_w2c`` (3) as arrays
    (BOP's ``bop_datasets_format.md``)."""
    out = {}
    for im, cam in _per_image(path, "scene_camera").items():
        where = f"{path} image {im}"
        json_value(cam, "object", where)
        K = json_numbers(json_field(cam, "cam_K", "list", where), (3, 3), f"{where} 'cam_K'")
        if not (K[0, 0] > 0 and K[1, 1] > 0):
            raise InputFileError(f"{where}: cam_K has focal lengths {K[0, 0]:g}, {K[1, 1]:g}; they must be positive")
        rec = {"cam_K": K, "K": spec_K(K), "depth_scale": json_field(cam, "depth_scale", "positive number", where)}
        for key, shape in (("cam_R_w2c", (3, 3)), ("cam_t_w2c", (3,))):
            if cam.get(key) is not None:
                rec[key] = json_numbers(cam[key], shape, f"{where} '{key}'")
        out[im] = rec
    return out


def _objects_per_image(path, what: str, read_object) -> dict:
    """A BOP file holding per image a list of objects: ``read_object(entry, where)`` of each."""
    out = {}
    for im, objs in _per_image(path, what).items():
        where = f"{path} image {im}"
        out[im] = [read_object(json_value(o, "object", f"{where} object {k}"), f"{where} object {k}")
                   for k, o in enumerate(json_value(objs, "list", where))]
    return out


def _gt(gt: dict, where: str) -> dict:
    return {"cam_R_m2c": json_numbers(json_field(gt, "cam_R_m2c", "list", where), (3, 3), f"{where} 'cam_R_m2c'"),
            "cam_t_m2c": json_numbers(json_field(gt, "cam_t_m2c", "list", where), 3, f"{where} 'cam_t_m2c'"),
            "obj_id": json_field(gt, "obj_id", "non-negative integer", where)}


_GT_INFO = {"px_count_all": "non-negative integer", "px_count_valid": "non-negative integer",
            "px_count_visib": "non-negative integer", "visib_fract": "number"}


def _gt_info(info: dict, where: str) -> dict:
    rec = {key: json_field(info, key, kind, where) for key, kind in _GT_INFO.items()}
    for key in ("bbox_obj", "bbox_visib"):
        box = json_numbers(json_field(info, key, "list", where), 4, f"{where} '{key}'")
        if not np.all(box == np.round(box)):
            raise InputFileError(f"{where} '{key}': must be 4 integers [x, y, w, h]; fix the file")
        rec[key] = [int(v) for v in box]
    return rec


def read_scene_gt(path) -> dict:
    """scene_gt.json: per image a list of ``cam_R_m2c`` (3x3), ``cam_t_m2c`` (3, mm), ``obj_id``."""
    return _objects_per_image(path, "scene_gt", _gt)


def read_scene_gt_info(path) -> dict:
    """scene_gt_info.json: per image a list of boxes (``[x, y, w, h]`` integers), pixel counts
    and ``visib_fract``."""
    return _objects_per_image(path, "scene_gt_info", _gt_info)


def read_models_info(path) -> dict:
    """models_info.json: per object id its ``diameter`` (mm, > 0) and the rest as written."""
    data = json_value(read_json_file(path, "models_info"), "object", str(path))
    out = {}
    for key, info in data.items():
        if not (key.isdigit() and len(key) < 10):
            raise InputFileError(f"{path}: key {key[:20]!r} is not an object id")
        out[int(key)] = dict(json_value(info, "object", f"{path} object {key}"),
                             diameter=json_field(info, "diameter", "positive number", f"{path} object {key}"))
    return out


def read_models_rendered(path) -> dict:
    """models_rendered.json (sunlit's, beside models_info.json): per object id what the renderer
    made of its file - ``vertices``, ``triangles``, ``distinct_triangles`` (distinct vertex sets)
    and the bounds ``min_mm``, ``max_mm`` (3 each)."""
    data = json_value(read_json_file(path, "models_rendered"), "object", str(path))
    out = {}
    for key, rec in data.items():
        where = f"{path} object {key[:20]!r}"
        if not (key.isdigit() and len(key) < 10):
            raise InputFileError(f"{path}: key {key[:20]!r} is not an object id")
        json_value(rec, "object", where)
        out[int(key)] = {"vertices": json_field(rec, "vertices", "non-negative integer", where),
                         "triangles": json_field(rec, "triangles", "non-negative integer", where),
                         "distinct_triangles": json_field(rec, "distinct_triangles", "non-negative integer", where),
                         "min_mm": json_numbers(json_field(rec, "min_mm", "list", where), 3, f"{where} 'min_mm'"),
                         "max_mm": json_numbers(json_field(rec, "max_mm", "list", where), 3, f"{where} 'max_mm'")}
    return out


def read_coco(path) -> dict:
    """scene_gt_coco.json's annotations by image id (each an object with integer ``image_id``)."""
    data = json_value(read_json_file(path, "COCO"), "object", str(path))
    by_image: dict = {}
    for k, a in enumerate(json_field(data, "annotations", "list", str(path), default=[])):
        json_value(a, "object", f"{path} annotation {k}")
        by_image.setdefault(json_field(a, "image_id", "integer", f"{path} annotation {k}"), []).append(a)
    return by_image


def gather_chunk(root, chunk: int, records: list, names: dict | None = None) -> None:
    """The chunk's scene_camera / scene_gt / scene_gt_info / scene_gt_coco from the frame records;
    ``names``: each obj_id's COCO category name (else ``obj_{id:06d}``)."""
    d = chunk_dir(root, chunk)
    records = sorted(records, key=lambda r: r["im"])
    atomic_write_json(d / "scene_camera.json", {str(r["im"]): r["camera"] for r in records})
    atomic_write_json(d / "scene_gt.json", {str(r["im"]): r["gt"] for r in records})
    atomic_write_json(d / "scene_gt_info.json", {str(r["im"]): r["gt_info"] for r in records})
    images, anns = [], []
    for r in records:
        h, w = r["size"][1], r["size"][0]
        images.append({"id": r["im"], "file_name": f"rgb/{r['im']:06d}.png", "width": w, "height": h})
        for k, (gt, info, rle) in enumerate(zip(r["gt"], r["gt_info"], r["rle_visib"])):
            if info["px_count_visib"] <= 0:
                continue
            anns.append({"id": len(anns) + 1, "image_id": r["im"], "category_id": gt["obj_id"], "iscrowd": 0,
                         "area": info["px_count_visib"], "bbox": info["bbox_visib"], "segmentation": rle,
                         "gt_index": k})
    cats = sorted({gt["obj_id"] for r in records for gt in r["gt"]})
    atomic_write_json(d / "scene_gt_coco.json", {
        "info": {"description": "sunlit dataset make", "version": "1"}, "licenses": [],
        "categories": [{"id": c, "name": (names or {}).get(c, f"obj_{c:06d}"), "supercategory": "object"}
                       for c in cats],
        "images": images, "annotations": anns})


def category_names(files) -> dict:
    """COCO category names of the object library's files (obj_id k + 1 for ``files[k]``): each
    file's stem, or its whole name where two files share a stem."""
    stems = [Path(f).stem for f in files]
    return {k + 1: (s if stems.count(s) == 1 else Path(f).name) for k, (f, s) in enumerate(zip(files, stems))}


def gather(root, names: dict | None = None) -> dict:
    """The BOP files of every chunk from the frame records on disk, and the dataset's stats;
    ``names``: the COCO category names by obj_id (:func:`category_names`)."""
    root = Path(root)
    chunks: dict = {}
    for f in sorted((root / "train_pbr").glob("*/frames/*.json")):
        r = read_json(f, "frame record")
        chunks.setdefault(r["chunk"], []).append(r)
    for c, recs in chunks.items():
        gather_chunk(root, c, recs, names)
    recs = [r for v in chunks.values() for r in v]
    rendered: dict = {}
    for r in recs:
        rendered.update(r.get("rendered_models", {}))
    if rendered:
        atomic_write_json(root / "models" / "models_rendered.json", {k: rendered[k] for k in sorted(rendered, key=int)})
    dropped = sum(r["dropped"] for r in recs)
    accepted = sum(r["accepted"] for r in recs)
    return {"frames": len(recs), "objects_dropped": dropped, "objects_accepted": accepted,
            "accepted_fraction": accepted / dropped if dropped else None,
            "max_penetration_mm": max((r["physics"].get("max_penetration_mm", 0) for r in recs), default=None),
            "rejected": {k: sum(r["rejected"][k] for r in recs) for k in (recs[0]["rejected"] if recs else {})},
            "settle_frames_median": float(np.median([r["physics"]["frames"] for r in recs])) if recs else None,
            "physics_seconds_median": float(np.median([r["seconds"]["physics"] for r in recs])) if recs else None,
            "render_seconds_median": float(np.median([r["seconds"]["render"] for r in recs])) if recs else None,
            "peak_rss_mb_max": max((r["peak_rss_mb"] for r in recs), default=None)}


__all__ = ["BOP_TO_SPEC_PX", "DEPTH_SCALE", "bop_K", "category_names", "chunk_dir", "coco_rle", "frame_paths",
           "gather", "gather_chunk", "mask_bbox", "models_info", "read_coco", "read_json_file", "read_models_info",
           "read_models_rendered", "read_png", "read_scene_camera", "read_scene_gt", "read_scene_gt_info",
           "rle_matches", "spec_K", "write_depth_png", "write_models", "write_ply_mm"]
