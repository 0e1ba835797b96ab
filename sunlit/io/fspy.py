"""fSpy project files (``.fspy``): the camera a user matched in fSpy, read
into SPEC's conventions (:func:`read_fspy`), and sunlit's calibration
written as a project fSpy opens (:func:`write_fspy`).

The layout is fSpy's (its project file, version 1): a 16-byte header -- the
magic ``fspy``, then little-endian uint32 version, byte length of the state
JSON, byte length of the image -- then the state JSON, then the image file's
bytes. The state's ``cameraParameters`` is fSpy's solved camera:

- ``principalPoint`` {x, y} in fSpy's *image plane* coordinates: origin at
  the image centre, y up, in units of half the image's longer side (a wide
  image spans x in [-1, 1]); SPEC's continuous pixels are then
  ``cx = W/2 + x * s``, ``cy = H/2 - y * s`` with ``s = max(W, H) / 2``.
- ``horizontalFieldOfView`` (radians): ``fx = fy = (W/2) / tan(hfov/2)``;
  ``relativeFocalLength`` is the focal length in the image plane's units.
- ``cameraTransform.rows``: 4 x 4 camera -> world, the camera OpenGL-style
  (x right, y up, looking down -z); ``viewTransform`` is its inverse. The
  world's axes are the ones the user gave the vanishing points (with
  fSpy's defaults and Blender's importer, +Z up).
- ``imageWidth``, ``imageHeight``: pixels.

The translation is in the reference distance's unit when
``calibrationSettingsBase.referenceDistanceAxis`` is set, else in fSpy's
arbitrary units (the origin 10 units from the camera). fSpy re-solves the
camera from the control points when it opens a project, so the writer also
writes control points that give the same camera: two vanishing points of
ground axes, the principal point as a manual control point, the origin and
a 1 m reference distance along the first axis.
"""
from __future__ import annotations

import json
import math
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sunlit.errors import InputFileError, ParameterError
from sunlit.geometry.camera import Camera

MAGIC = b"fspy"
VERSION = 1
HEADER = struct.Struct("<4sIII")
#: fSpy's reference distance units in metres (None: no unit, no scale)
UNIT_METRES = {"No unit": None, "Millimeters": 1e-3, "Centimeters": 1e-2, "Meters": 1.0, "Kilometers": 1e3,
               "Inches": 0.0254, "Feet": 0.3048, "Miles": 1609.344}
#: OpenGL camera axes (y up, looking down -z) <-> OpenCV's (y down, z forward)
GL_TO_CV = np.diag([1.0, -1.0, -1.0])


@dataclass
class FspyCamera:
    """The camera of an fSpy project in SPEC's conventions.

    ``camera``: ``K`` in SPEC's continuous pixels for the project's image
    size, and ``world_to_camera`` (OpenCV camera axes) from fSpy's world --
    in metres when ``metres_per_unit`` is known, else in fSpy's units.
    ``metres_per_unit``: the reference distance's unit, None without one.
    """

    camera: Camera
    metres_per_unit: float | None
    image: bytes

    @property
    def up(self) -> np.ndarray:
        """fSpy's world +Z in camera space (OpenCV axes)."""
        return self.camera.world_to_camera[:3, :3] @ np.array([0.0, 0.0, 1.0])

    @property
    def camera_height(self) -> float | None:
        """The camera centre's world z (metres) when the project has a reference distance, else None."""
        if self.metres_per_unit is None:
            return None
        M = self.camera.world_to_camera
        return float((-M[:3, :3].T @ M[:3, 3])[2])


def _bad(path, why: str) -> InputFileError:
    return InputFileError(f"--camera {path}: {why}")


def _matrix(params, key, path) -> np.ndarray:
    try:
        m = np.array(params[key]["rows"], dtype=np.float64)
    except (KeyError, TypeError, ValueError):
        raise _bad(path, f"cameraParameters.{key}.rows is not a 4 x 4 matrix") from None
    if m.shape != (4, 4) or not np.all(np.isfinite(m)):
        raise _bad(path, f"cameraParameters.{key}.rows is not a 4 x 4 matrix of finite numbers")
    return m


def _number(params, key, path, lo=-math.inf, hi=math.inf) -> float:
    v = params.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo < v < hi:
        raise _bad(path, f"cameraParameters.{key} is {v!r}, not a number in ({lo:g}, {hi:g})")
    return float(v)


def parse_fspy(data: bytes, path="FILE.fspy") -> tuple[dict, bytes]:
    """The state JSON (a dict) and the image bytes of an fSpy project's
    bytes; an :class:`InputFileError` naming ``path`` when the header, the
    lengths or the JSON are not fSpy's."""
    if len(data) < HEADER.size:
        raise _bad(path, f"{len(data)} bytes, shorter than fSpy's {HEADER.size}-byte header")
    magic, version, n_state, n_image = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise _bad(path, f"not an fSpy project (it starts with {magic!r}, not b'fspy')"
                         + ("; a camera.json goes in the scene folder" if Path(path).suffix.lower() == ".json" else ""))
    if version != VERSION:
        raise _bad(path, f"fSpy project version {version}; sunlit reads version {VERSION}")
    if HEADER.size + n_state + n_image != len(data):
        raise _bad(path, f"the header gives {n_state} bytes of state and {n_image} of image, but the file has "
                         f"{len(data) - HEADER.size} after it (truncated or corrupt)")
    try:
        state = json.loads(data[HEADER.size:HEADER.size + n_state].decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _bad(path, f"its state is not JSON ({exc.__class__.__name__}: {exc})") from None
    if not isinstance(state, dict):
        raise _bad(path, "its state is not a JSON object")
    return state, bytes(data[HEADER.size + n_state:])


def camera_from_state(state: dict, path="FILE.fspy") -> tuple[Camera, float | None]:
    """SPEC's camera (:class:`Camera`, world_to_camera in OpenCV axes, in
    metres when the reference distance has a unit) and the metres per fSpy
    unit (None without a reference distance) from fSpy's state."""
    params = state.get("cameraParameters")
    if not isinstance(params, dict):
        raise _bad(path, "the project has no solved camera (cameraParameters); calibrate it in fSpy and save")
    W, H = (_number(params, k, path, 0, 1e6) for k in ("imageWidth", "imageHeight"))
    if not (W.is_integer() and H.is_integer()):
        raise _bad(path, f"imageWidth, imageHeight {W:g} x {H:g} are not whole pixels")
    hfov = _number(params, "horizontalFieldOfView", path, 0, math.pi)
    pp = params.get("principalPoint")
    try:
        px, py = float(pp["x"]), float(pp["y"])
    except (KeyError, TypeError, ValueError):
        raise _bad(path, "cameraParameters.principalPoint is not {x, y}") from None
    if not (math.isfinite(px) and math.isfinite(py)):
        raise _bad(path, "cameraParameters.principalPoint is not finite")
    s = max(W, H) / 2.0
    f = (W / 2.0) / math.tan(hfov / 2.0)
    K = np.array([[f, 0.0, W / 2.0 + px * s], [0.0, f, H / 2.0 - py * s], [0.0, 0.0, 1.0]])
    c2w = _matrix(params, "cameraTransform", path)
    if "viewTransform" in params and not np.allclose(_matrix(params, "viewTransform", path) @ c2w, np.eye(4),
                                                     atol=1e-4):
        raise _bad(path, "viewTransform is not the inverse of cameraTransform")
    R = c2w[:3, :3]
    rigid = np.allclose(R.T @ R, np.eye(3), atol=1e-4) and np.linalg.det(R) > 0
    if not rigid or not np.allclose(c2w[3], [0, 0, 0, 1]):
        raise _bad(path, "cameraTransform is not a rotation and a translation")
    base = state.get("calibrationSettingsBase") or {}
    metres = None
    if base.get("referenceDistanceAxis"):
        unit = base.get("referenceDistanceUnit")
        if unit not in UNIT_METRES:
            raise _bad(path, f"referenceDistanceUnit {unit!r} is none of fSpy's ({', '.join(UNIT_METRES)})")
        metres = UNIT_METRES[unit]
    R_wc = GL_TO_CV @ R.T                       # world -> OpenCV camera
    M = np.eye(4)
    M[:3, :3] = R_wc
    M[:3, 3] = -R_wc @ (c2w[:3, 3] * (metres or 1.0))
    return Camera(K=K, width=int(W), height=int(H), world_to_camera=M), metres


def read_fspy(path, image_size: tuple[int, int] | None = None) -> FspyCamera:
    """An fSpy project as :class:`FspyCamera`; ``image_size`` (W, H) is the
    photo's, which the project's image must match. Bad files and another
    image size raise :class:`InputFileError` (one line, naming ``path``)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise _bad(path, f"cannot be read ({exc.strerror or exc})") from None
    state, image = parse_fspy(data, path)
    camera, metres = camera_from_state(state, path)
    if image_size is not None and (camera.width, camera.height) != tuple(int(v) for v in image_size):
        raise _bad(path, f"is for a {camera.width} x {camera.height} image, the photo is "
                         f"{int(image_size[0])} x {int(image_size[1])}")
    return FspyCamera(camera=camera, metres_per_unit=metres, image=image)


# --- writing -----------------------------------------------------------------------------------------------------

def _image_plane(uv, W, H) -> tuple[float, float]:
    """SPEC continuous pixels -> fSpy image plane (centre 0, y up, half the longer side = 1)."""
    s = max(W, H) / 2.0
    return float((uv[0] - W / 2.0) / s), float((H / 2.0 - uv[1]) / s)


def _relative(uv, W, H) -> dict:
    """SPEC continuous pixels -> fSpy's relative control-point coordinates ([0, 1], y down)."""
    return {"x": float(uv[0] / W), "y": float(uv[1] / H)}


def _rows(m) -> dict:
    return {"rows": [[float(x) for x in row] for row in np.asarray(m)]}


def _axis(name: str, positive: bool) -> str:
    return f"{name}{'Positive' if positive else 'Negative'}"


def fspy_state(camera: Camera) -> dict:
    """fSpy's project state for a SPEC camera whose ``world_to_camera`` (OpenCV axes, metres) maps a world
    with +Z up and the ground at z = 0, the origin on it in view, +X and +Y of the ground not parallel to the
    image (their vanishing points finite): the solved ``cameraParameters`` and the 2-vanishing-point control
    points fSpy solves to the same camera when it opens the project (principal point manual, origin, a 1 m
    reference distance along +X)."""
    K, W, H = camera.K, camera.width, camera.height
    M = np.asarray(camera.world_to_camera, np.float64)
    R, t = M[:3, :3], M[:3, 3]
    if abs(K[0, 0] / K[1, 1] - 1.0) > 1e-6:
        raise ParameterError("fSpy's cameras have square pixels (fx = fy)")

    def project(X):
        x = K @ (R @ X + t)
        return x[:2] / x[2]

    cam_pos = -R.T @ t
    if cam_pos[2] <= 0:
        raise ParameterError("the camera is not above the ground: no fSpy project")
    vps, axes, lines = [], [], []
    for i, name in enumerate(("x", "y")):
        d = R[:, i]                                  # the world axis in camera space
        axes.append(_axis(name, d[2] >= 0))          # fSpy's vanishing point: the direction ahead of the camera
        if abs(d[2]) < 1e-3:
            raise ParameterError(f"the world's {name} axis is parallel to the image: its vanishing point is "
                                 "at infinity, which fSpy cannot take")
        vp = K @ (d if d[2] > 0 else -d)
        vps.append(vp[:2] / vp[2])
    axes.append(_axis("z", (R[2, 0] >= 0) == (R[2, 1] >= 0)))     # fSpy's third axis: the first x the second
    # two ground lines along each axis, either side of the origin, their ends in front of the camera
    r = 0.25 * float(np.linalg.norm(cam_pos))
    for i in range(2):
        e, o = np.eye(3)[i], np.eye(3)[1 - i]
        segs = []
        for side in (-1.0, 1.0):
            a, b = side * r * o - r * e, side * r * o + r * e
            if (R @ a + t)[2] <= 0 or (R @ b + t)[2] <= 0:
                raise ParameterError("the ground around the origin is not in front of the camera")
            segs.append([_relative(project(a), W, H), _relative(project(b), W, H)])
        lines.append({"lineSegments": segs})
    third = {"lineSegments": [[_relative(project(side * r * np.array([1.0, 1.0, 0]) / 2), W, H),
                                _relative(project(side * r * np.array([1.0, 1.0, 0]) / 2 + [0, 0, r]), W, H)]
                               for side in (-1.0, 1.0)]}
    origin = project(np.zeros(3))
    handle = project(np.array([1.0, 0.0, 0.0]))      # 1 m along +X from the origin
    to_vp = np.array([vps[0][0] / W - origin[0] / W, vps[0][1] / H - origin[1] / H])
    to_vp /= np.linalg.norm(to_vp)
    offset = float(np.dot([handle[0] / W - origin[0] / W, handle[1] / H - origin[1] / H], to_vp))
    s = max(W, H) / 2.0
    f_rel = K[0, 0] / s
    hfov = 2.0 * math.atan(W / (2.0 * K[0, 0]))
    vfov = 2.0 * math.atan(H / (2.0 * K[1, 1]))
    c2w = np.eye(4)
    c2w[:3, :3] = (GL_TO_CV @ R).T                   # OpenGL camera -> world
    c2w[:3, 3] = cam_pos
    vp3 = K @ (R[:, 2] if R[2, 2] > 0 else -R[:, 2])
    vp_list = [_image_plane(v, W, H) for v in vps]
    vp_list.append(_image_plane(vp3[:2] / vp3[2], W, H) if abs(vp3[2]) > 1e-9 else (0.0, 1e9))
    return {
        "globalSettings": {"calibrationMode": "TwoVanishingPoints", "overlay3DGuide": "XYGridFloor",
                           "imageOpacity": 0.6},
        "calibrationSettingsBase": {
            "referenceDistanceAxis": "xPositive", "referenceDistance": 1.0, "referenceDistanceUnit": "Meters",
            "cameraData": {"presetId": None, "presetData": None, "customSensorWidth": 36.0,
                           "customSensorHeight": 36.0 * H / W},
            "firstVanishingPointAxis": axes[0], "secondVanishingPointAxis": axes[1]},
        "calibrationSettings1VP": {"principalPointMode": "Manual", "absoluteFocalLength": 36.0 * K[0, 0] / W,
                                   "horizonMode": "Default"},
        "calibrationSettings2VP": {"principalPointMode": "Manual", "quadModeEnabled": False},
        "controlPointsStateBase": {
            "principalPoint": _relative(K[:2, 2], W, H), "origin": _relative(origin, W, H),
            "referenceDistanceAnchor": _relative(origin, W, H), "referenceDistanceHandleOffsets": [0.0, offset],
            "firstVanishingPoint": lines[0]},
        "controlPointsState1VP": {"horizon": [{"x": 0.2, "y": 0.5}, {"x": 0.8, "y": 0.5}]},
        "controlPointsState2VP": {"secondVanishingPoint": lines[1], "thirdVanishingPoint": third},
        "cameraParameters": {
            "principalPoint": dict(zip("xy", _image_plane(K[:2, 2], W, H))),
            "viewTransform": _rows(np.linalg.inv(c2w)), "cameraTransform": _rows(c2w),
            "horizontalFieldOfView": hfov, "verticalFieldOfView": vfov,
            "vanishingPoints": [dict(zip("xy", v)) for v in vp_list], "vanishingPointAxes": axes,
            "relativeFocalLength": f_rel, "imageWidth": int(W), "imageHeight": int(H)},
    }


def fspy_bytes(state: dict, image: bytes) -> bytes:
    """A project file's bytes: fSpy's header, the state JSON, the image."""
    blob = json.dumps(state).encode("utf-8")
    return HEADER.pack(MAGIC, VERSION, len(blob), len(image)) + blob + bytes(image)


def write_fspy(path, camera: Camera, image: bytes) -> None:
    """Write ``camera`` (see :func:`fspy_state`) and the photo's file bytes as an fSpy project, atomically."""
    from sunlit.io.atomic import atomic_output
    blob = fspy_bytes(fspy_state(camera), image)
    with atomic_output(path) as tmp:
        Path(tmp).write_bytes(blob)


__all__ = ["FspyCamera", "camera_from_state", "fspy_bytes", "fspy_state", "parse_fspy", "read_fspy", "write_fspy"]
