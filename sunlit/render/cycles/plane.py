"""The proxy plane: a large quad through the plane's point, Lambertian with an
albedo constant or projected from the camera (Texture Coordinate -> Window),
a shadow catcher; with ``radiance`` its glossy and transmission rays from the
camera's path see the photo itself on it (optionally only beyond the sunlight
map's rectangle, where the map does not light it)."""
from __future__ import annotations

from pathlib import Path

import bpy
import numpy as np

from sunlit.render.cycles.arrays import image_from_array
from sunlit.render.cycles.frame import camera_space_position
from sunlit.render.cycles.materials import principled_material


def add_plane(sc, plane, camera, tmpdir: Path):
    """A large quad through ``plane.point`` with albedo constant or projected
    from the camera (Texture Coordinate -> Window), as a shadow catcher."""
    n = plane.normal
    t1 = np.cross(n, [0.0, 0.0, 1.0] if abs(n[2]) < 0.9 else [1.0, 0.0, 0.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    s = plane.half_size
    c = plane.point
    verts = [tuple(c + s * (a * t1 + b * t2)) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    me = bpy.data.meshes.new("proxy_plane")
    me.from_pydata(verts, [], [(0, 1, 2, 3)])
    me.update()
    if np.dot(np.array(me.polygons[0].normal), n) < 0:
        me.flip_normals()
    obj = bpy.data.objects.new("proxy_plane", me)
    sc.collection.objects.link(obj)
    from sunlit.scene.description import Material
    lambert = Material(base_color=(1.0, 1.0, 1.0), roughness=1.0, specular=0.0)
    mat = principled_material("proxy_plane", lambert)
    nt = mat.node_tree
    bsdf = next(x for x in nt.nodes if x.type == "BSDF_PRINCIPLED")
    if isinstance(plane.albedo, np.ndarray):
        img = image_from_array(plane.albedo, "plane_albedo", tmpdir)
        tc = nt.nodes.new("ShaderNodeTexCoord")
        tex = nt.nodes.new("ShaderNodeTexImage")
        tex.image = img
        tex.extension = "EXTEND"
        nt.links.new(tc.outputs["Window"], tex.inputs["Vector"])
        nt.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    else:
        bsdf.inputs["Base Color"].default_value = (*plane.albedo, 1.0)
    if plane.radiance is not None:
        # glossy / transmission rays see the photo itself on the plane
        out = next(x for x in nt.nodes if x.type == "OUTPUT_MATERIAL")
        rad = nt.nodes.new("ShaderNodeTexImage")
        rad.image = image_from_array(np.asarray(plane.radiance, np.float32), "plane_radiance", tmpdir)
        rad.extension = "EXTEND"
        tc2 = nt.nodes.new("ShaderNodeTexCoord")
        nt.links.new(tc2.outputs["Window"], rad.inputs["Vector"])
        emit = nt.nodes.new("ShaderNodeEmission")
        nt.links.new(rad.outputs["Color"], emit.inputs["Color"])
        lp = nt.nodes.new("ShaderNodeLightPath")
        either = nt.nodes.new("ShaderNodeMath")
        either.operation = "MAXIMUM"
        nt.links.new(lp.outputs["Is Glossy Ray"], either.inputs[0])
        nt.links.new(lp.outputs["Is Transmission Ray"], either.inputs[1])
        # ... straight from the camera's path (no diffuse bounce before: the plane lit
        # through the object stays the lit plane)
        first = nt.nodes.new("ShaderNodeMath")
        first.operation = "LESS_THAN"
        first.inputs[1].default_value = 0.5
        nt.links.new(lp.outputs["Diffuse Depth"], first.inputs[0])
        fac = _multiply(nt, either.outputs[0], first.outputs[0])
        # ... in front of the camera (behind it the window coordinates mirror)
        sep = nt.nodes.new("ShaderNodeSeparateXYZ")
        nt.links.new(camera_space_position(sc, nt), sep.inputs[0])
        ahead = nt.nodes.new("ShaderNodeMath")
        ahead.operation = "GREATER_THAN"
        ahead.inputs[1].default_value = 1e-3
        nt.links.new(sep.outputs["Z"], ahead.inputs[0])
        fac = _multiply(nt, fac, ahead.outputs[0])
        if plane.radiance_valid is not None:       # where the photo shows the plane
            valid = nt.nodes.new("ShaderNodeTexImage")
            mask = np.repeat(np.asarray(plane.radiance_valid, np.float32)[..., None], 3, axis=2)
            valid.image = image_from_array(mask, "plane_radiance_valid", tmpdir)
            valid.extension = "EXTEND"
            valid.interpolation = "Closest"
            nt.links.new(tc2.outputs["Window"], valid.inputs["Vector"])
            fac = _multiply(nt, fac, valid.outputs["Color"])
        if plane.radiance_beyond is not None:
            fac = _times_outside_rectangle(sc, nt, fac, plane.radiance_beyond, plane.radiance_inset)
        mix = nt.nodes.new("ShaderNodeMixShader")
        nt.links.new(fac, mix.inputs["Fac"])
        nt.links.new(bsdf.outputs["BSDF"], mix.inputs[1])
        nt.links.new(emit.outputs["Emission"], mix.inputs[2])
        nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
        mat.cycles.emission_sampling = "NONE"   # not a light: only the rays that hit it see the photo
    me.materials.append(mat)
    obj.is_shadow_catcher = bool(plane.shadow_catcher)
    return obj


def _multiply(nt, a, b):
    node = nt.nodes.new("ShaderNodeMath")
    node.operation = "MULTIPLY"
    nt.links.new(a, node.inputs[0])
    nt.links.new(b, node.inputs[1])
    return node.outputs[0]


def _times_outside_rectangle(sc, nt, fac, slm, inset: float):
    """``fac`` x (the shading point lies outside the sunlight map's
    rectangle, shrunk to ``inset`` of its size, projected along -v): the
    point's map coordinates are dot products with the map's axes
    (orthographic along v)."""
    rel = nt.nodes.new("ShaderNodeVectorMath")
    rel.operation = "SUBTRACT"
    rel.inputs[1].default_value = tuple(float(x) for x in slm.center)
    nt.links.new(camera_space_position(sc, nt), rel.inputs[0])
    inside = None
    for axis, size in ((slm.axis_x, slm.size[0]), (slm.axis_y, slm.size[1])):
        dot = nt.nodes.new("ShaderNodeVectorMath")
        dot.operation = "DOT_PRODUCT"
        dot.inputs[1].default_value = tuple(float(x) for x in axis)
        nt.links.new(rel.outputs["Vector"], dot.inputs[0])
        ab = nt.nodes.new("ShaderNodeMath")
        ab.operation = "ABSOLUTE"
        nt.links.new(dot.outputs["Value"], ab.inputs[0])
        lt = nt.nodes.new("ShaderNodeMath")
        lt.operation = "LESS_THAN"
        lt.inputs[1].default_value = 0.5 * inset * float(size)
        nt.links.new(ab.outputs[0], lt.inputs[0])
        inside = lt.outputs[0] if inside is None else _multiply(nt, inside, lt.outputs[0])
    outside = nt.nodes.new("ShaderNodeMath")
    outside.operation = "SUBTRACT"
    outside.inputs[0].default_value = 1.0
    nt.links.new(inside, outside.inputs[1])
    return _multiply(nt, fac, outside.outputs[0])
