"""A folder of object meshes for the dataset generator (``--objects DIR``).

Every ``.ply``, ``.obj``, ``.stl``, ``.glb`` / ``.gltf`` file directly in the
folder is one object, numbered 1, 2, ... in file-name order (BOP's ``obj_id``).
Vertices are read with trimesh (quads and n-gons triangulated, every
vertex kept in the file's order) in the file's own frame (glTF's +Y-up as
stored; the renderer maps Blender's import back to it) and scaled to metres by
``--units`` (m, cm or mm). A model whose largest extent is under 5 mm or over
5 m is refused as absurd (a CAD file in millimetres read as metres is 1000x too
big) with the ``--units`` that would fix it, and so is one that spans no
volume (flat, a line: the physics drops its convex hull), before anything is
written. glTF files keep their own PBR materials; the others get randomized
ones (see the dataset pipeline).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sunlit.errors import InputFileError, ParameterError
from sunlit.geometry.mesh import vertex_normals
from sunlit.io.files import check_input_file
from sunlit.io.native import captured_native_output
from sunlit.validate import check_path

MESH_EXTENSIONS = (".ply", ".obj", ".stl", ".glb", ".gltf")
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}


@dataclass
class ObjectModel:
    """One object: ``obj_id``, its ``path``, ``scale`` (file units -> m), ``vertices`` in metres
    (the file's frame), triangle ``faces`` and whether the file carries its own materials."""

    obj_id: int
    path: Path
    scale: float
    vertices: np.ndarray
    faces: np.ndarray
    own_material: bool

    @property
    def extent_m(self) -> float:
        return float(np.max(self.vertices.max(axis=0) - self.vertices.min(axis=0)))


_NO_FACES = "has no faces (empty, a point cloud, or unreadable); each object must be a surface mesh"


def _load_trimesh(path, unreadable: str):
    """The file through trimesh in its own frame, as stored: no vertex merged, reordered or
    dropped (``process=False``; OBJ ``maintain_order``: one vertex per ``v`` line, however many
    texture coordinates it has), quads and n-gons triangulated (n - 2 triangles each), a glTF
    scene's meshes under their node transforms; an STL's facet corners merged where they
    coincide (STL stores each facet's own three)."""
    import trimesh
    ext = path.suffix.lower()
    kwargs = {"maintain_order": True} if ext == ".obj" else {}
    try:
        with captured_native_output():
            mesh = trimesh.load_mesh(str(path), process=False, **kwargs)
    except Exception as exc:        # trimesh raises what its parsers raise
        msg = str(exc).strip().splitlines()[-1][:120] if str(exc).strip() else type(exc).__name__
        raise InputFileError(f"{path}: {unreadable} ({msg})") from None
    if ext == ".stl" and len(mesh.faces):
        mesh.merge_vertices(merge_tex=True, merge_norm=True)
    return mesh


def _ply_normals(mesh):
    """A PLY's own vertex normals (nx, ny, nz), or None (trimesh keeps a PLY's elements as read
    in its metadata: a dict of columns for ASCII, a structured array for binary)."""
    raw = getattr(mesh, "metadata", {}).get("_ply_raw", {}).get("vertex", {}).get("data")
    names = raw.keys() if isinstance(raw, dict) else getattr(getattr(raw, "dtype", None), "names", None) or ()
    if not {"nx", "ny", "nz"} <= set(names):
        return None
    N = np.stack([np.asarray(raw[k], np.float64).ravel() for k in ("nx", "ny", "nz")], axis=1)
    return N if N.shape == (len(mesh.vertices), 3) and np.all(np.isfinite(N)) else None


def read_mesh_arrays(path, what: str = "mesh", normals: bool = False, empty: str | None = None):
    """Vertices and triangles of a mesh file (trimesh, :func:`_load_trimesh`: the one mesh
    reader of every path, quads and n-gons triangulated as Blender renders them), and with
    ``normals`` unit vertex normals (a PLY's own, else the area-weighted sum of the faces'
    by their winding). InputFileError (``empty``: its text) when the file is not a regular
    file, holds no triangles, has NaN/inf vertices or faces naming vertices it does not have."""
    path = check_input_file(path, what)
    mesh = _load_trimesh(path, empty or _NO_FACES)
    V = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), np.float64).reshape(-1, 3)
    F = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), np.int64).reshape(-1, 3)
    if len(V) == 0 or len(F) == 0:
        raise InputFileError(f"{path}: {empty or _NO_FACES}")
    if not np.all(np.isfinite(V)):
        raise InputFileError(f"{path}: has NaN/inf vertex coordinates; re-export the mesh")
    if F.min() < 0 or F.max() >= len(V):
        raise InputFileError(f"{path}: has faces naming vertex {int(F.max() if F.max() >= len(V) else F.min())} "
                             f"of {len(V)}; the file is damaged - re-export the mesh")
    if not normals:
        return V, F
    N = vertex_normals(V, F, _ply_normals(mesh))
    return V, F, N


def check_solid(path, V) -> None:
    """The vertices span a volume: the convex hull the physics drops exists (Qhull)."""
    from scipy.spatial import ConvexHull, QhullError
    try:
        ConvexHull(V)
    except (QhullError, ValueError):
        raise InputFileError(f"{path}: spans no volume (its vertices are flat, on a line or one point); each object "
                             "must be a solid for the physics - re-export the mesh") from None


def read_object_library(folder, units: str = "m") -> list[ObjectModel]:
    """The objects of ``folder`` (module docstring)."""
    folder = Path(folder)
    if units not in UNITS:
        raise ParameterError(f"--units must be one of {', '.join(UNITS)}, got {units!r}")
    if not folder.is_dir():
        raise InputFileError(f"--objects {folder}: is not a folder of meshes (.ply/.obj/.stl/.glb/.gltf)")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in MESH_EXTENSIONS and p.is_file())
    if not files:
        raise InputFileError(f"--objects {folder}: holds no .ply/.obj/.stl/.glb/.gltf meshes")
    out = []
    for k, path in enumerate(files):
        check_path("--objects", path)
        V, F = read_mesh_arrays(path)
        check_solid(path, V)
        s = UNITS[units]
        extent = float(np.max(V.max(axis=0) - V.min(axis=0))) * s
        if not 0.005 <= extent <= 5.0:
            fix = min(UNITS, key=lambda u: abs(np.log(float(np.max(V.max(0) - V.min(0))) * UNITS[u] / 0.2)))
            raise ParameterError(f"{path}: is {extent:.4g} m across in {units} - absurd for an object; if the file "
                                 f"is in other units give --units {fix}")
        out.append(ObjectModel(obj_id=k + 1, path=path, scale=s, vertices=V * s, faces=F,
                               own_material=path.suffix.lower() in (".glb", ".gltf")))
    return out


__all__ = ["MESH_EXTENSIONS", "UNITS", "ObjectModel", "check_solid", "read_mesh_arrays", "read_object_library"]
