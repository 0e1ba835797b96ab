"""Where objects can be dropped in a scanned room: up, the floor, free table tops.

* :func:`scan_up` — the world's up from the capture poses: people hold a
  camera roughly upright, so the mean of the cameras' up axes (-y of the
  OpenCV camera) is close to it; it is then snapped to the area-weighted mean
  normal of the mesh's faces within 25 degrees of it (the floor and table
  tops), which is level to the scan's own accuracy.
* :func:`support_surfaces` — faces within ``max_tilt_deg`` of level, grouped by
  height in 2 cm bins; the floor is the lowest group holding at least 15% of
  the level area, tables the groups between 0.25 and 1.5 m above it with at
  least ``min_area`` m^2; a face with something within 10 cm above it (the
  underside of a slab) is not a support.
* :func:`drop_candidates` — points sampled on those faces (by area) that are
  free: nothing above them within ``clearance`` m (not under a table), and the
  support continues for ``footprint`` m in four directions at the same height
  (not at an edge), all by ray casting against the mesh.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sunlit.errors import ParameterError


def rotation_to_z(up) -> np.ndarray:
    """The rotation taking ``up`` to +Z (the smallest one; a half turn about x for -Z)."""
    u = np.asarray(up, np.float64) / np.linalg.norm(up)
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(u, z)
    c = float(u @ z)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def face_normals_areas(V, F):
    """Unit normals (by the winding) and areas of the triangles."""
    V, F = np.asarray(V, np.float64), np.asarray(F, np.int64)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    a = np.linalg.norm(n, axis=1)
    return n / np.maximum(a, 1e-30)[:, None], a / 2


def scan_up(V, F, cam_from_world_list) -> np.ndarray:
    """The scan's up (unit, world frame); see the module docstring."""
    ups = [-np.asarray(M, np.float64)[1, :3] for M in cam_from_world_list]   # R^T (0, -1, 0) = -row 1
    u = np.mean(ups, axis=0)
    if np.linalg.norm(u) < 1e-6:
        raise ParameterError("the frames' cameras point every way: cannot tell the scan's up; give --up X,Y,Z")
    u /= np.linalg.norm(u)
    n, a = face_normals_areas(V, F)
    for _ in range(2):
        near = np.abs(n @ u) > np.cos(np.radians(25))
        if not near.any():
            break
        m = (n[near] * np.sign(n[near] @ u)[:, None] * a[near, None]).sum(axis=0)
        u = m / np.linalg.norm(m)
    return u


@dataclass
class Support:
    """Level faces that can hold objects: ``faces`` (indices into the mesh), their
    ``heights`` along up, ``floor`` height, and ``kind`` per face ("floor" / "table")."""

    faces: np.ndarray
    heights: np.ndarray
    floor: float
    kind: np.ndarray
    area: float


def support_surfaces(V, F, up, raycaster=None, max_tilt_deg: float = 10.0, min_area: float = 0.1) -> Support:
    """The floor and table tops (module docstring); ParameterError when no floor is found.
    With a ``raycaster`` a level face counts only when nothing lies within 10 cm above it
    (the underside of a table top or of a floor slab is level too; scans' windings do not
    say which side is up)."""
    n, a = face_normals_areas(V, F)
    V = np.asarray(V, np.float64)
    F = np.asarray(F, np.int64)
    u = np.asarray(up, np.float64) / np.linalg.norm(up)
    level = np.abs(n @ u) > np.cos(np.radians(max_tilt_deg))
    h = V[F].mean(axis=1) @ u
    if raycaster is not None and level.any():
        c = V[F[level]].mean(axis=1) + 0.002 * u
        t, _, _ = raycaster.cast(c, np.broadcast_to(u, c.shape))
        level[np.nonzero(level)[0][t < 0.1]] = False
    if not level.any():
        raise ParameterError("no floor found in the scan: no level faces (is the mesh a room, with its up "
                             "along the cameras' up?)")
    bins = np.floor(h[level] / 0.02).astype(np.int64)
    ub, inv = np.unique(bins, return_inverse=True)
    area = np.bincount(inv, weights=a[level])
    total = area.sum()
    floor_bin = next((b for b, ar in zip(ub, area) if ar >= 0.15 * total), None)
    if floor_bin is None or total < min_area:
        raise ParameterError("no floor found in the scan: no level surface holds 15% of the level area; "
                             "scan the floor, or check the mesh's scale and up")
    floor = (floor_bin + 0.5) * 0.02
    idx = np.nonzero(level)[0]
    hh = h[idx]
    on_floor = np.abs(hh - floor) <= 0.03
    table = np.zeros(len(idx), bool)
    for b, ar in zip(ub, area):
        z = (b + 0.5) * 0.02
        if 0.25 <= z - floor <= 1.5 and ar >= min_area:
            table |= np.abs(hh - z) <= 0.011
    keep = on_floor | table
    return Support(faces=idx[keep], heights=hh[keep], floor=float(floor),
                   kind=np.where(on_floor[keep], "floor", "table"), area=float(a[idx[keep]].sum()))


def drop_candidates(raycaster, V, F, support: Support, up, n: int, rng, clearance: float = 1.0,
                    footprint: float = 0.1) -> np.ndarray:
    """Up to ``n`` free points (K, 3) on the support faces (module docstring)."""
    V, F = np.asarray(V, np.float64), np.asarray(F, np.int64)
    u = np.asarray(up, np.float64) / np.linalg.norm(up)
    _, a = face_normals_areas(V, F[support.faces])
    pick = rng.choice(len(support.faces), size=4 * n, p=a / a.sum())
    tri = V[F[support.faces[pick]]]
    r1, r2 = rng.uniform(size=(2, len(pick)))
    s = np.sqrt(r1)
    pts = (1 - s)[:, None] * tri[:, 0] + (s * (1 - r2))[:, None] * tri[:, 1] + (s * r2)[:, None] * tri[:, 2]
    lift = pts + 0.01 * u
    t, _, _ = raycaster.cast(lift, np.broadcast_to(u, pts.shape))
    ok = t > clearance
    e1 = np.cross(u, [1.0, 0, 0] if abs(u[0]) < 0.9 else [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    for d in (e1, -e1, e2, -e2):
        q = lift + footprint * d
        t_side, _, _ = raycaster.cast(lift, np.broadcast_to(d, pts.shape))
        ok &= t_side > footprint                           # no wall within the footprint
        t_down, _, _ = raycaster.cast(q + 0.05 * u, np.broadcast_to(-u, pts.shape))
        ok &= np.abs(t_down - 0.06) < 0.02                 # the surface continues at the same height
    return pts[ok][:n]


__all__ = ["Support", "drop_candidates", "face_normals_areas", "rotation_to_z", "scan_up", "support_surfaces"]
