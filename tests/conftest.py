"""Shared test fixtures: an analytic photo of a box room (exact camera,
layout, albedo, shading and sun patch) for the photo-only estimators, and a
tiny scene folder of a floor under the camera for the command-line tests;
the colour noise textures the structure-from-motion tests ray-cast; under
pytest-xdist (the README's ``-n 2``) a system temp folder of each worker's own."""
import os
import shutil
import signal
import tempfile
from dataclasses import dataclass

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sunlit.geometry.camera import Camera, K_from_fov
from sunlit.geometry.layout import box_labels


@dataclass
class BoxRoom:
    image: np.ndarray        # linear RGB
    camera: Camera
    up: np.ndarray           # world up in camera space
    rotation: np.ndarray     # columns a, b, up (world axes in camera space)
    normals: np.ndarray      # the six faces' outward normals (layout order)
    distances: np.ndarray
    labels: np.ndarray
    depth: np.ndarray
    albedo: np.ndarray
    shading: np.ndarray
    sun: np.ndarray          # (H, W) bool: the sun patch on the floor
    sun_ratio: float
    window: np.ndarray       # (H, W) bool: sky seen through a window in the back wall


def box_room_photo(width=320, height=240, fov=62.0, pitch=-24.0, yaw=18.0, roll=2.0,
                   camera_height=1.5, sun_ratio=4.0, ss=3) -> BoxRoom:
    """A Manhattan room seen from inside: checkered floor, pale walls with a
    few vertical stripes, a ceiling, and a rectangular sun patch on the floor.
    Rendered by ray casting at ``ss`` x supersampling (antialiased edges)."""
    # world axes in camera space (columns a = right, b = forward, up) for a
    # level camera, then yaw about up, pitch about the camera x axis, roll
    base = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    R = (Rotation.from_euler("z", roll, degrees=True) * Rotation.from_euler("x", -pitch, degrees=True)
         * Rotation.from_euler("y", yaw, degrees=True)).as_matrix()
    axes = R @ base
    a, b, up = axes[:, 0], axes[:, 1], axes[:, 2]
    normals = np.stack([-up, up, a, -a, b, -b])
    distances = np.array([camera_height, 2.7 - camera_height, 2.2, 2.6, 4.0, 1.0])
    K = K_from_fov(width, height, fov)
    big = Camera(K=K_from_fov(width * ss, height * ss, fov), width=width * ss, height=height * ss)
    rays = big.pixel_rays()
    lab, t = box_labels(rays, normals, distances)
    P = rays * t[..., None]
    xa, yb, zu = P @ a, P @ b, P @ up
    albedo = np.zeros(P.shape, np.float32)
    floor_check = ((np.floor(xa / 0.5) + np.floor(yb / 0.5)) % 2).astype(np.float32)
    colours = {1: (0.8, 0.8, 0.78), 2: (0.7, 0.62, 0.5), 3: (0.55, 0.62, 0.7), 4: (0.68, 0.7, 0.6),
               5: (0.6, 0.6, 0.6)}
    fl = lab == 0
    albedo[fl] = (0.42 + 0.16 * floor_check[fl])[:, None] * np.array([1.0, 0.95, 0.9])
    for k, c in colours.items():
        m = lab == k
        albedo[m] = c
        if k in (2, 3, 4):                     # vertical stripes (door frames, panels)
            s = (np.floor(((yb if k in (2, 3) else xa)[m]) / 0.7) % 3 == 0)
            albedo[m] = np.where(s[:, None], np.array(c) * 0.6, np.array(c))
    env = np.array([0.30, 0.32, 0.36])
    face_env = np.array([1.0, 0.45, 0.8, 0.7, 0.6, 0.9])
    shading = face_env[lab][..., None] * env
    sun = fl & (xa > -0.3) & (xa < 1.1) & (yb > 2.0) & (yb < 3.2)
    shading = shading + sun[..., None] * (sun_ratio - 1.0) * face_env[0] * env
    image = albedo * shading
    # a window in the back wall showing a bright sky
    window = (lab == 4) & (np.abs(xa - 0.3) < 0.6) & (zu > -0.4) & (zu < 0.6)
    image[window] = (2.0, 2.3, 2.8)
    down = lambda x: cv2.resize(x.astype(np.float32), (width, height), interpolation=cv2.INTER_AREA)
    depth = down(P[..., 2])
    lab_small = cv2.resize(lab.astype(np.int16), (width, height), interpolation=cv2.INTER_NEAREST)
    sun_small = down(sun.astype(np.float32)) > 0.5
    window_small = down(window.astype(np.float32)) > 0.5
    return BoxRoom(image=down(image), camera=Camera(K=K, width=width, height=height), up=up,
                   rotation=axes, normals=normals, distances=distances, labels=lab_small, depth=depth,
                   albedo=down(albedo), shading=down(shading), sun=sun_small, sun_ratio=sun_ratio, window=window_small)


def pytest_configure(config):
    """An xdist worker gets a system temp folder of its own (``TMPDIR``, inherited by the commands the
    tests start): tests that clear ``sunlit-*`` folders from the system temp folder, or check that none is
    left, then see only their own worker's."""
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    if worker and not hasattr(config, "_sunlit_tmp"):
        config._sunlit_tmp = tempfile.mkdtemp(prefix=f"sunlit-tests-{worker}-")
        os.environ["TMPDIR"] = tempfile.tempdir = config._sunlit_tmp


def pytest_unconfigure(config):
    if getattr(config, "_sunlit_tmp", None):
        tempfile.tempdir = None
        shutil.rmtree(config._sunlit_tmp, ignore_errors=True)


@pytest.fixture
def alarm():
    """Fail instead of hanging (a FIFO read would block forever)."""
    def boom(*_):
        raise TimeoutError("a read blocked")
    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(60)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


@pytest.fixture(scope="session")
def box_room():
    return box_room_photo()


FLOOR_W, FLOOR_H, FLOOR_F = 32, 24, 30.0


def write_floor_scene(folder):
    """A floor 1 unit below the camera (OpenCV y down): rows >= H/2 see it, the
    rows above are sky (depth 0 = unknown); given sun shading, envmap and sun
    direction, so an insertion needs no estimation."""
    from sunlit.io.scene_folder import SceneFolder, write_scene_folder
    W, H, F = FLOOR_W, FLOOR_H, FLOOR_F
    K = np.array([[F, 0, W / 2], [0, F, H / 2], [0, 0, 1.0]])
    rows = np.arange(H) + 0.5
    dy = (rows - H / 2) / F                        # ray y per unit z
    z = np.where(dy > 0, 1.0 / np.where(dy > 0, dy, 1.0), 0.0)   # y = 1 on the floor
    depth = np.repeat(z[:, None], W, axis=1).astype(np.float32)
    normal = np.zeros((H, W, 3), np.float32)
    normal[...] = [0.0, -1.0, 0.0]
    img = np.full((H, W, 3), 0.4, np.float32)
    write_scene_folder(folder, SceneFolder(
        path=None, image=img, camera=Camera(K=K, width=W, height=H), depth=depth, normal=normal,
        shading_sun=np.full((H, W, 3), 0.8, np.float32), envmap=np.full((16, 32, 3), 0.3, np.float32),
        lighting={"sun_direction": [0.3, -1.0, 0.2]}))
    return folder


@pytest.fixture
def floor_scene(tmp_path):
    return write_floor_scene(tmp_path / "scene")


# ---------------------------------------------------------------------------
# A ray-cast scanned room (light-source issue): mesh, frames, depth, truth
# ---------------------------------------------------------------------------

from sunlit.bench.scans import box_room_mesh, box_room_normals, pose_looking, raycast_frame  # noqa: E402


@dataclass
class SynthScan:
    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    frames: list            # [(codes uint8 HxWx3, depth m, K, pose)]
    exposures: np.ndarray
    sun: np.ndarray
    lamp: np.ndarray
    lamp_radius: float


@pytest.fixture(scope="session")
def synth_scan():
    """A box room (4 x 2.6 x 5 m) with a window in the far wall, a clipped lamp sphere, the sun
    shining through the window onto the floor (ray-cast), filmed in 28 auto-exposed 8-bit
    frames plus 2 looking at the sun; depth has holes at the window."""
    pytest.importorskip("open3d")
    from sunlit.bench.scans import uv_sphere
    from sunlit.colour import linear_to_srgb
    from sunlit.geometry.raycast import MeshRaycaster
    V, F = box_room_mesh(n=40)
    cen = V[F].mean(axis=1)
    window = ((np.abs(cen[:, 2] - 2.5) < 1e-6) & (np.abs(cen[:, 0] - 0.3) < 0.8)
              & (cen[:, 1] > -1.15) & (cen[:, 1] < 0.2))
    F = F[~window]
    N = box_room_normals(V)
    lamp, r = np.array([-1.0, 0.2, 0.8]), 0.08
    lv, lf = uv_sphere(lamp, r, 8, 12)
    ln = (lv - lamp) / r
    F = np.concatenate([F, lf + len(V)])
    V = np.concatenate([V, lv])
    N = np.concatenate([N, ln])
    sun = np.array([0.1, -0.45, 1.0])
    sun /= np.linalg.norm(sun)
    rc = MeshRaycaster(V, F)
    rgb = 0.12 + 0.08 * (1 + np.sin(1.3 * V[:, [0]] + 0.2) * np.cos(0.7 * V[:, [2]])) * np.array([[1.0, 0.9, 0.8]])
    floor = V[:, 1] > 1.29
    t, _, _ = rc.cast(V[floor] - 1e-3 * np.array([0, 1.0, 0]), np.broadcast_to(sun, (floor.sum(), 3)))
    lit = np.zeros(len(V), bool)
    lit[np.nonzero(floor)[0][~np.isfinite(t)]] = True
    rgb[lit] += 1.2
    rgb[len(V) - len(lv):] = 60.0 * np.array([1.0, 0.85, 0.7])

    def sky(d):
        out = np.tile([0.6, 0.7, 0.9], (len(d), 1))
        out[d @ sun > np.cos(np.radians(1.0))] = 3000.0
        return out
    K = np.array([[70.0, 0, 48], [0, 70, 36], [0, 0, 1]])
    frames, exposures = [], []
    poses = [pose_looking(np.radians(12 * k), np.radians(-15 + 20 * np.sin(k)), [0.4 * np.sin(k / 3), 0.0, -0.5])
             for k in range(28)]
    yaw, pitch = np.arctan2(sun[0], sun[2]), np.arcsin(-sun[1])
    poses += [pose_looking(yaw, pitch, [0.0, 0.3, -0.6]), pose_looking(yaw + 0.05, pitch, [0.2, 0.2, -0.4])]
    for pose in poses:
        rad, depth = raycast_frame(rc, F, rgb, K, pose, 96, 72, sky)
        lum = rad @ np.array([0.2126, 0.7152, 0.0722])
        e = 0.18 / np.mean(np.minimum(lum, np.percentile(lum, 95)))
        codes = np.round(linear_to_srgb(np.clip(rad * e, 0, 1)) * 255).astype(np.uint8)
        frames.append((codes, depth, K, pose))
        exposures.append(e)
    return SynthScan(V, F, N, frames, np.array(exposures), sun, lamp, r)


def write_synth_scan(s, folder, drop_pose=None, frames=None):
    """A :class:`SynthScan` as a scan folder (docs/SPEC.md): mesh.ply, frames/, depth/ (mm),
    frames.json; ``frames`` limits it to those frame indices; ``drop_pose`` leaves one pose out."""
    import json
    from pathlib import Path

    from sunlit.io.scan import write_ply_mesh
    folder = Path(folder)
    (folder / "frames").mkdir(parents=True)
    (folder / "depth").mkdir()
    write_ply_mesh(folder / "mesh.ply", s.vertices, s.faces)
    entries = []
    for k, (codes, depth, K, pose) in enumerate(s.frames):
        if frames is not None and k not in frames:
            continue
        cv2.imwrite(str(folder / f"frames/{k:06d}.png"), codes[..., ::-1])
        cv2.imwrite(str(folder / f"depth/{k:06d}.png"), np.round(depth * 1000).astype(np.uint16))
        e = {"file": f"frames/{k:06d}.png", "depth": f"depth/{k:06d}.png", "K": K.tolist(),
             "cam_from_world": pose.tolist()}
        if k == drop_pose:
            del e["cam_from_world"]
        entries.append(e)
    (folder / "frames.json").write_text(json.dumps({"frames": entries}))
    return folder


@pytest.fixture(scope="session")
def write_scan():
    """:func:`write_synth_scan`, for the tests that write a scan folder."""
    return write_synth_scan


def _noise_texture(seed, n=256, lo=0.0, hi=1.0):
    """Multi-scale colour noise in [lo, hi] (each channel the same noise shifted: the colour detail SIFT
    needs to match views), n x n x 3."""
    r = np.random.default_rng(seed)
    img = np.zeros((n, n), np.float32)
    for s in (4, 8, 16, 32):
        img += cv2.resize(r.random((n // s, n // s)).astype(np.float32), (n, n), interpolation=cv2.INTER_CUBIC) * s
    img = (img - img.min()) / (img.max() - img.min())
    return lo + (hi - lo) * np.stack([img, np.roll(img, 37, 0), np.roll(img, 71, 1)], -1)


@pytest.fixture(scope="session")
def noise_texture():
    """:func:`_noise_texture` (seed, n=256, lo=0, hi=1) for ray-cast multi-view captures."""
    return _noise_texture
