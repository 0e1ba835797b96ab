"""Pieces of a triangle mesh given as arrays (vertices (N, 3), faces (M, 3) of vertex indices)."""
from __future__ import annotations

import numpy as np


def submesh(V, F, keep_faces):
    """The faces ``keep_faces`` (bool per face) of a mesh as a mesh of its own: (V', F', used),
    ``used`` the indices in ``V`` of the vertices kept (``V' = V[used]``)."""
    faces = np.asarray(F)[keep_faces]
    used = np.unique(faces)
    remap = np.full(len(V), -1)
    remap[used] = np.arange(len(used))
    return np.asarray(V)[used], remap[faces], used


def convex_hull(vertices):
    """The convex hull of a point set as a mesh: (hull vertices, faces indexing them)."""
    from scipy.spatial import ConvexHull
    h = ConvexHull(vertices)
    return vertices[h.vertices], np.searchsorted(h.vertices, h.simplices)


def vertex_normals(V, F, normals=None) -> np.ndarray:
    """Unit vertex normals: ``normals`` (a file's own) normalised, else the area-weighted sum of
    the faces' normals by their winding (Open3D's ``compute_vertex_normals``)."""
    V, F = np.asarray(V, np.float64), np.asarray(F, np.int64)
    if normals is None:
        normals = np.zeros_like(V)
        fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        for k in range(3):
            np.add.at(normals, F[:, k], fn)
    N = np.asarray(normals, np.float64)
    return N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-12)


__all__ = ["convex_hull", "submesh", "vertex_normals"]
