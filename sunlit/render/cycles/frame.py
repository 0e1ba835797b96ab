"""The world's frame. sunlit's scenes are in camera space (OpenCV axes), and a
render builds them there; the .blend hand-off moves them into a Z-up world
(:func:`sunlit.geometry.plane.z_up_frame`): an empty named
:data:`CAMERA_SPACE` holds ``world_from_camera``, every top-level object is
moved by it (:func:`move_to_world`), and the shaders that work in camera
space read their position through that empty's Object coordinates
(:func:`camera_space_position`) or turn world directions back
(:func:`camera_from_world_rotation`). Without the empty the world is camera
space and nothing changes."""
from __future__ import annotations

import bpy
import mathutils
import numpy as np

from sunlit.render.cycles.arrays import blender_matrix

CAMERA_SPACE = "camera_space"


def add_camera_space(sc, world_from_camera: np.ndarray):
    """The empty whose local coordinates are camera space (OpenCV axes)."""
    obj = bpy.data.objects.new(CAMERA_SPACE, None)
    sc.collection.objects.link(obj)
    obj.matrix_world = blender_matrix(world_from_camera)
    obj.empty_display_size = 0.1
    obj.hide_render = True
    return obj


def world_from_camera(sc) -> np.ndarray | None:
    """The 4 x 4 camera-space -> world matrix, None when the world is camera space."""
    obj = sc.objects.get(CAMERA_SPACE)
    return None if obj is None else np.array(obj.matrix_world, np.float64)


def camera_from_world_rotation(sc) -> np.ndarray | None:
    """The 3 x 3 rotation taking world directions to camera space, None when they are the same."""
    M = world_from_camera(sc)
    return None if M is None else M[:3, :3].T


def camera_space_position(sc, nt):
    """A shader socket with the shading point in camera space: the Geometry
    position, or the Object coordinates of :data:`CAMERA_SPACE`."""
    obj = sc.objects.get(CAMERA_SPACE)
    if obj is None:
        return nt.nodes.new("ShaderNodeNewGeometry").outputs["Position"]
    tc = nt.nodes.new("ShaderNodeTexCoord")
    tc.object = obj
    return tc.outputs["Object"]


def move_to_world(sc, bake=("proxy_plane",)) -> None:
    """Every top-level object but :data:`CAMERA_SPACE` moved by
    ``world_from_camera``; the meshes named in ``bake`` get the move in their
    vertices (their origin at the world's, their vertices in world units)."""
    M = world_from_camera(sc)
    if M is None:
        return
    T = blender_matrix(M)
    for obj in sc.objects:
        if obj.parent is None and obj.name != CAMERA_SPACE:
            obj.matrix_world = T @ obj.matrix_world
    for name in bake:
        obj = sc.objects.get(name)
        if obj is not None and obj.type == "MESH":
            obj.data.transform(obj.matrix_world)
            obj.matrix_world = mathutils.Matrix.Identity(4)
