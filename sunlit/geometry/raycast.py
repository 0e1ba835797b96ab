"""Ray casting against a triangle mesh (Open3D's ``RaycastingScene``, Embree on the CPU).

Open3D is imported when a :class:`MeshRaycaster` is built (it is slow to
import), so the rest of sunlit does not pay for it.
"""
from __future__ import annotations

import numpy as np

from sunlit.errors import MissingDependencyError, ParameterError


class MeshRaycaster:
    """Cast rays against ``vertices`` (N x 3) and triangle ``faces`` (M x 3).

    Examples
    --------
    >>> rc = MeshRaycaster([[-1, -1, 2], [1, -1, 2], [0, 1, 2]], [[0, 1, 2]])
    >>> round(float(rc.cast([[0, 0, 0]], [[0, 0, 1]])[0][0]), 5)   # float32 inside
    2.0
    """

    def __init__(self, vertices, faces):
        try:
            import open3d as o3d
        except ImportError as e:   # pragma: no cover - a dependency of sunlit
            raise MissingDependencyError(f"ray casting needs open3d ({e}); pip install open3d") from e
        v = np.asarray(vertices, dtype=np.float32).reshape(-1, 3)
        f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        if len(f) == 0 or f.min() < 0 or f.max() >= len(v):
            raise ParameterError(f"mesh faces must index its {len(v)} vertices (got {len(f)} faces)")
        if not np.all(np.isfinite(v)):
            raise ParameterError("mesh vertices must be finite")
        self._o3d = o3d
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(o3d.core.Tensor(v), o3d.core.Tensor(f.astype(np.uint32)))

    def cast(self, origins, directions, chunk: int = 1 << 20):
        """Nearest hits of rays ``origins + t directions``.

        Returns
        -------
        t_hit : (R,) float64, inf where a ray misses (in units of ``|directions|``)
        triangle : (R,) int64, -1 where it misses
        uv : (R, 2) float64 barycentric coordinates of the hit (weights of vertices 1 and 2)
        """
        o = np.asarray(origins, dtype=np.float32).reshape(-1, 3)
        d = np.asarray(directions, dtype=np.float32).reshape(-1, 3)
        o, d = np.broadcast_arrays(o, d)
        n = len(d)
        t = np.empty(n)
        tri = np.empty(n, dtype=np.int64)
        uv = np.empty((n, 2))
        for s in range(0, n, chunk):
            rays = np.concatenate([o[s:s + chunk], d[s:s + chunk]], axis=1)
            ans = self.scene.cast_rays(self._o3d.core.Tensor(np.ascontiguousarray(rays)))
            t[s:s + chunk] = ans["t_hit"].numpy()
            ids = ans["primitive_ids"].numpy().astype(np.int64)
            ids[~np.isfinite(t[s:s + chunk])] = -1
            tri[s:s + chunk] = ids
            uv[s:s + chunk] = ans["primitive_uvs"].numpy()
        return t, tri, uv

    def occluded(self, origins, directions, chunk: int = 1 << 20) -> np.ndarray:
        """Whether each ray ``origins + t directions`` (t > 0) meets the mesh: ``isfinite`` of
        :meth:`cast`'s ``t_hit``, from Embree's any-hit query (cheaper: no nearest hit, no hit data)."""
        o = np.asarray(origins, dtype=np.float32).reshape(-1, 3)
        d = np.asarray(directions, dtype=np.float32).reshape(-1, 3)
        o, d = np.broadcast_arrays(o, d)
        out = np.empty(len(d), bool)
        for s in range(0, len(d), chunk):
            rays = np.ascontiguousarray(np.concatenate([o[s:s + chunk], d[s:s + chunk]], axis=1))
            out[s:s + chunk] = self.scene.test_occlusions(self._o3d.core.Tensor(rays)).numpy()
        return out

    def closest(self, points):
        """The nearest mesh point to each of ``points`` (N, 3) and its triangle's index."""
        q = np.asarray(points, dtype=np.float32).reshape(-1, 3)
        ans = self.scene.compute_closest_points(self._o3d.core.Tensor(np.ascontiguousarray(q)))
        return ans["points"].numpy().astype(np.float64), ans["primitive_ids"].numpy().astype(np.int64)

    def visible_points(self, points, centre, candidates=None) -> np.ndarray:
        """Which ``points`` (N, 3) a viewer at ``centre`` sees: the ray to each first meets the
        mesh at the point itself (within 1e-3 of its distance, at least 2 mm). ``candidates``
        (N,) bool limits the rays cast (the rest are not visible)."""
        P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        c = np.asarray(centre, dtype=np.float64)
        vis = np.zeros(len(P), bool)
        idx = np.arange(len(P)) if candidates is None else np.nonzero(candidates)[0]
        if len(idx) == 0:
            return vis
        d = P[idx] - c
        t, _, _ = self.cast(np.broadcast_to(c, d.shape), d)
        length = np.linalg.norm(d, axis=1)
        vis[idx] = t * length >= length - np.maximum(1e-3 * length, 2e-3)
        return vis
