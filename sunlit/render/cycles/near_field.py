"""The near field that reflections and refractions in the object see besides
the envmap and the lit plane (``--near-field mesh`` and ``room``): the photo on
the depth map's surface (:func:`add_backdrop`) and the room's walls and
ceiling showing the envmap with the room's parallax (:func:`add_room_box`).
Both emit, are no lights, and are seen by glossy and transmission rays only."""
from __future__ import annotations

from pathlib import Path

import bpy
import numpy as np

from sunlit.geometry.depth_mesh import depth_map_triangles
from sunlit.render.cycles.arrays import image_from_array
from sunlit.render.cycles.frame import camera_space_position
from sunlit.render.cycles.materials import empty_material
from sunlit.render.cycles.world import envmap_lookup


def add_backdrop(sc, backdrop, tmpdir: Path):
    """The photo on the depth map's surface, emissive, seen only by glossy and
    transmission rays (see :class:`sunlit.scene.Backdrop`); the surface is the depth map's
    triangulation (:func:`sunlit.geometry.depth_mesh.depth_map_triangles`, the receivers' too)."""
    verts, tris, pix, _ = depth_map_triangles(backdrop.points, backdrop.valid, backdrop.max_depth_jump)
    if len(tris) == 0:
        return None
    me = bpy.data.meshes.new("backdrop")
    me.vertices.add(len(verts))
    me.vertices.foreach_set("co", verts.astype(np.float32).ravel())
    me.loops.add(tris.size)
    me.loops.foreach_set("vertex_index", tris.astype(np.int32).ravel())
    me.polygons.add(len(tris))
    me.polygons.foreach_set("loop_start", np.arange(0, tris.size, 3, dtype=np.int32))
    me.polygons.foreach_set("loop_total", np.full(len(tris), 3, np.int32))
    H, W = backdrop.valid.shape
    uv = me.uv_layers.new(name="UVMap")
    vpix = pix[tris.ravel()].astype(np.float32)
    uv.data.foreach_set("uv", np.stack([(vpix[:, 0] + 0.5) / W, 1.0 - (vpix[:, 1] + 0.5) / H],
                                       axis=1).ravel())
    me.update()
    me.validate()
    obj, nt, out = _glossy_and_transmission_emitter(sc, "backdrop", me)
    em = nt.nodes.new("ShaderNodeEmission")
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = image_from_array(backdrop.radiance, "backdrop", tmpdir)
    tex.extension = "EXTEND"
    nt.links.new(tex.outputs["Color"], em.inputs["Color"])
    nt.links.new(em.outputs["Emission"], out.inputs["Surface"])
    return obj


def _glossy_and_transmission_emitter(sc, name, me):
    """The object of mesh ``me`` with an empty node material that emits and is no
    light (only rays that hit it see it), visible to glossy and transmission rays
    only: ``(object, node_tree, output)``."""
    obj = bpy.data.objects.new(name, me)
    sc.collection.objects.link(obj)
    mat, nt, out = empty_material(name)
    mat.cycles.emission_sampling = "NONE"   # not a light: only rays that hit it see it
    me.materials.append(mat)
    obj.visible_camera = False
    obj.visible_diffuse = False
    obj.visible_shadow = False
    obj.visible_volume_scatter = False
    return obj, nt, out


def add_room_box(sc, room, origin, envmap, tmpdir: Path, scale=None):
    """The room's walls and ceiling (:class:`sunlit.geometry.layout.RoomBox`,
    no floor: the proxy plane is the floor), facing inwards, emitting the
    envmap along (wall point - ``origin``), times ``scale`` per channel
    when given; glossy and transmission rays only."""
    if envmap is None or room is None:
        return None
    C = room.corners()
    # faces by corner index (bit 0 = up, bits 1, 2 = the walls); the floor (bit 0 clear on all four) is left out
    faces = [(1, 3, 7, 5), (0, 1, 5, 4), (2, 6, 7, 3), (0, 2, 3, 1), (4, 5, 7, 6)]
    me = bpy.data.meshes.new("room_box")
    me.from_pydata([tuple(c) for c in C], [], faces)
    me.update()
    centre = C.mean(axis=0)
    for poly in me.polygons:           # normals inwards, towards the room's centre
        if np.dot(np.array(poly.normal), centre - np.array(poly.center)) < 0:
            poly.flip()
    me.update()
    obj, nt, out = _glossy_and_transmission_emitter(sc, "room_box", me)
    sub = nt.nodes.new("ShaderNodeVectorMath")
    sub.operation = "SUBTRACT"
    sub.inputs[1].default_value = tuple(float(x) for x in origin)
    nt.links.new(camera_space_position(sc, nt), sub.inputs[0])
    image = bpy.data.images.get("envmap") or image_from_array(envmap.radiance, "envmap", tmpdir)
    env = envmap_lookup(nt, sub.outputs["Vector"], image)
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Strength"].default_value = float(envmap.strength)
    colour = env.outputs["Color"]
    if scale is not None:
        mul = nt.nodes.new("ShaderNodeVectorMath")
        mul.operation = "MULTIPLY"
        mul.inputs[1].default_value = tuple(float(x) for x in np.broadcast_to(np.asarray(scale, float), 3))
        nt.links.new(colour, mul.inputs[0])
        colour = mul.outputs["Vector"]
    nt.links.new(colour, em.inputs["Color"])
    nt.links.new(em.outputs["Emission"], out.inputs["Surface"])
    return obj
