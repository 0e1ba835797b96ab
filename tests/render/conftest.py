"""Shared fixtures for the Cycles tests: tiny renders (<= 128 px, few samples)."""
import bpy  # noqa: F401  (a hard dependency: fail, do not skip, if it is broken)
import numpy as np
import pytest


def write_sphere_obj(path, radius=1.0, n_lat=24, n_lon=48):
    """A UV sphere centred at the origin, as an OBJ file."""
    verts = [(0.0, radius, 0.0)]
    for i in range(1, n_lat):
        th = np.pi * i / n_lat
        for j in range(n_lon):
            ph = 2 * np.pi * j / n_lon
            verts.append((radius * np.sin(th) * np.cos(ph), radius * np.cos(th),
                          radius * np.sin(th) * np.sin(ph)))
    verts.append((0.0, -radius, 0.0))
    faces = []
    idx = lambda i, j: 1 + (i - 1) * n_lon + (j % n_lon)
    for j in range(n_lon):
        faces.append((0, idx(1, j + 1), idx(1, j)))
    for i in range(1, n_lat - 1):
        for j in range(n_lon):
            faces.append((idx(i, j), idx(i, j + 1), idx(i + 1, j + 1), idx(i + 1, j)))
    last = len(verts) - 1
    for j in range(n_lon):
        faces.append((last, idx(n_lat - 1, j), idx(n_lat - 1, j + 1)))
    with open(path, "w") as f:
        for v in verts:
            f.write("v %.6f %.6f %.6f\n" % v)
        for fc in faces:
            f.write("f " + " ".join(str(k + 1) for k in fc) + "\n")
    return path


@pytest.fixture
def sphere_obj(tmp_path):
    return write_sphere_obj(tmp_path / "sphere.obj")
