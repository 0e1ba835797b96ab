"""Meshes into Blender: a mesh file imported in its own frame
(:func:`import_mesh`, :func:`mesh_bounds`, :func:`mesh_stats`) and an inline
:class:`sunlit.scene.Mesh` as an object (:func:`inline_mesh_object`).

Blender's glTF importer turns +Y-up into +Z-up (glTF front +Z becomes
Blender -Y); the OBJ, PLY and STL importers are called with Blender's own axes.
"""
from __future__ import annotations

import bpy
import numpy as np

from sunlit.errors import InputFileError
from sunlit.io.meshes import check_mesh_file
from sunlit.render.cycles.session import quiet_blender, reset_scene

# Blender's glTF importer turns +Y-up into +Z-up: (x, y, z)_blender = (x, -z, y)_gltf.
# This takes imported (Blender) coordinates back to the file's own frame.
_GLTF_BACK = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]], dtype=np.float64)


def import_mesh(path) -> tuple[list, list, np.ndarray]:
    """Import a mesh file in its own frame.

    Returns the imported top-level objects, the mesh objects, and the 4x4
    matrix taking their Blender coordinates back to the file's frame
    (identity but for glTF).
    """
    path = check_mesh_file(path, flag=None)
    ext = path.suffix.lower()
    before = set(bpy.data.objects)
    importers = {".obj": bpy.ops.wm.obj_import, ".ply": bpy.ops.wm.ply_import,
                 ".stl": bpy.ops.wm.stl_import}
    try:
        with quiet_blender():
            if ext in importers:   # forward Y, up Z = Blender's own axes: no conversion
                importers[ext](filepath=str(path), forward_axis="Y", up_axis="Z")
            else:
                bpy.ops.import_scene.gltf(filepath=str(path))
    except Exception as exc:  # importers raise RuntimeError with Blender's report
        msg = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
        raise InputFileError(f"{path}: cannot read mesh ({msg})") from exc
    new = [o for o in bpy.data.objects if o not in before]
    meshes = [o for o in new if o.type == "MESH" and len(o.data.vertices) > 0]
    if not meshes:
        raise InputFileError(f"{path}: the file holds no mesh vertices (empty or unreadable mesh)")
    if not any(len(o.data.polygons) for o in meshes):
        raise InputFileError(f"{path}: has no faces (a point cloud?); sunlit inserts surface meshes")
    back = _GLTF_BACK if ext in (".gltf", ".glb") else np.eye(4)
    top = [o for o in new if o.parent is None or o.parent not in new]
    return top, meshes, back


def world_vertices(meshes) -> np.ndarray:
    """The vertices of the mesh objects ``meshes`` in Blender world coordinates (N x 3)."""
    bpy.context.view_layer.update()
    pts = []
    for o in meshes:
        n = len(o.data.vertices)
        co = np.empty(n * 3, dtype=np.float64)
        o.data.vertices.foreach_get("co", co)
        co = co.reshape(n, 3)
        M = np.array(o.matrix_world)
        pts.append(co @ M[:3, :3].T + M[:3, 3])
    return np.concatenate(pts, axis=0)


def mesh_bounds(path):
    """Axis-aligned bounds of a mesh file in its own frame: (min, max, n_vertices)."""
    reset_scene()
    _, meshes, back = import_mesh(path)
    pts = world_vertices(meshes) @ back[:3, :3].T
    if not np.all(np.isfinite(pts)):
        raise InputFileError(f"{path}: mesh has NaN/inf vertex coordinates")
    return pts.min(axis=0), pts.max(axis=0), len(pts)


def mesh_stats(path) -> dict:
    """What Blender's importer makes of a mesh file, in the file's own frame and units: its
    ``vertices``, ``triangles`` (each n-gon's n - 2 loop triangles: what Cycles renders; the
    importers drop a polygon given twice), ``distinct_triangles`` (those with distinct vertex
    sets: two polygons can still share a triangle) and bounds ``min``, ``max`` (3 each)."""
    reset_scene()
    _, meshes, back = import_mesh(path)
    pts = world_vertices(meshes) @ back[:3, :3].T
    tris, base = [], 0
    for o in meshes:
        o.data.calc_loop_triangles()
        t = np.empty(len(o.data.loop_triangles) * 3, dtype=np.int64)
        o.data.loop_triangles.foreach_get("vertices", t)
        tris.append(t.reshape(-1, 3) + base)
        base += len(o.data.vertices)
    T = np.concatenate(tris, axis=0)
    return {"vertices": len(pts), "triangles": len(T), "distinct_triangles": len(np.unique(np.sort(T, axis=1), axis=0)),
            "min": pts.min(axis=0).tolist(), "max": pts.max(axis=0).tolist()}


def inline_mesh_object(sc, name: str, mesh):
    """A Blender object holding an inline :class:`sunlit.scene.Mesh` (faces
    as given), at the origin."""
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(v) for v in mesh.vertices], [], mesh.faces)
    me.update()
    me.validate()
    obj = bpy.data.objects.new(name, me)
    sc.collection.objects.link(obj)
    return obj
