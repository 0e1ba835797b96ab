"""The objects of a scene: inserted objects and scenery (a mesh file or an
inline mesh, placed and optionally re-materialled) and the shadow-catcher
meshes (:class:`sunlit.scene.ShadowCatcher`)."""
from __future__ import annotations

import bpy
import mathutils
import numpy as np

from sunlit.geometry.placement import placement_matrix
from sunlit.render.cycles.arrays import blender_matrix
from sunlit.render.cycles.materials import principled_material
from sunlit.render.cycles.meshes import import_mesh, inline_mesh_object, world_vertices


def add_object(sc, obj_desc, index: int, name: str = "object", pass_index: int = 1):
    """Import (or build, for an inline mesh), place and (optionally)
    re-material one :class:`SceneObject`. ``pass_index`` 1 marks a virtual
    object (its coverage is the render's alpha and mask), 0 scenery."""
    if obj_desc.mesh is not None:
        o = inline_mesh_object(sc, f"{name}{index}", obj_desc.mesh)
        top, meshes, back = [o], [o], np.eye(4)
    else:
        top, meshes, back = import_mesh(obj_desc.mesh_path)
    if obj_desc.placement is not None:
        pts = world_vertices(meshes) @ back[:3, :3].T
        M = placement_matrix(pts.min(axis=0), pts.max(axis=0), obj_desc.placement)
    elif obj_desc.transform is not None:
        M = obj_desc.transform
    else:
        M = np.eye(4)
    if obj_desc.mesh is not None:
        root = top[0]
        root.matrix_world = blender_matrix(M)
    else:
        root = bpy.data.objects.new(f"{name}{index}", None)
        sc.collection.objects.link(root)
        root.matrix_world = blender_matrix(M @ back)
        for o in top:
            o.parent = root
            o.matrix_parent_inverse = mathutils.Matrix.Identity(4)
    if obj_desc.material is not None or any(len(o.data.materials) == 0 for o in meshes):
        mat = principled_material(f"{name}{index}_material",
                                  obj_desc.material or _default_material())
        for o in meshes:
            if obj_desc.material is not None or len(o.data.materials) == 0:
                o.data.materials.clear()
                o.data.materials.append(mat)
    for o in meshes:
        o.pass_index = pass_index
    return root, M


def add_catcher(sc, catcher, i: int):
    """A :class:`ShadowCatcher` mesh: Lambertian, a Cycles shadow catcher (transparent in the
    film, its shadows in the Shadow Catcher pass, opaque to what lies behind it)."""
    from sunlit.scene.description import Material
    obj = inline_mesh_object(sc, f"catcher{i}", catcher.mesh)
    per_vertex = isinstance(catcher.albedo, np.ndarray)
    mat = principled_material(f"catcher{i}_material", Material(
        base_color=(0.5, 0.5, 0.5) if per_vertex else catcher.albedo, specular=0.0, roughness=1.0))
    if per_vertex:          # one albedo per vertex: a colour attribute as the base colour
        _vertex_colour(obj, mat, "albedo", catcher.albedo)
    if catcher.radiance is not None:
        attr = obj.data.color_attributes.new("radiance", "FLOAT_COLOR", "POINT")
        rgba = np.concatenate([catcher.radiance, np.ones((len(catcher.radiance), 1), np.float32)], axis=1)
        attr.data.foreach_set("color", rgba.ravel())
        nt = mat.node_tree
        out = next(n for n in nt.nodes if n.type == "OUTPUT_MATERIAL")
        bsdf = next(n for n in nt.nodes if n.type == "BSDF_PRINCIPLED")
        col = nt.nodes.new("ShaderNodeAttribute")
        col.attribute_name = "radiance"
        em = nt.nodes.new("ShaderNodeEmission")
        em.inputs["Strength"].default_value = 1.0
        nt.links.new(col.outputs["Color"], em.inputs["Color"])
        path = nt.nodes.new("ShaderNodeLightPath")
        mix = nt.nodes.new("ShaderNodeMixShader")       # camera rays: the lit catcher; all others: the radiance
        nt.links.new(path.outputs["Is Camera Ray"], mix.inputs["Fac"])
        nt.links.new(em.outputs["Emission"], mix.inputs[1])
        nt.links.new(bsdf.outputs["BSDF"], mix.inputs[2])
        nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
        mat.cycles.emission_sampling = "NONE"      # a room-sized emitter: found by the rays that hit it
    obj.data.materials.append(mat)
    obj.is_shadow_catcher = True
    obj.pass_index = 0
    if catcher.catch_only:   # camera rays alone: it catches, but neither lights, hides nor shadows the objects
        obj.visible_diffuse = obj.visible_glossy = obj.visible_transmission = False
        obj.visible_shadow = obj.visible_volume_scatter = False
    return obj


def _vertex_colour(obj, mat, name, rgb):
    """``rgb`` (N x 3, one per vertex) as the colour attribute ``name`` of ``obj``, the base colour of
    the Principled BSDF of ``mat``."""
    attr = obj.data.color_attributes.new(name, "FLOAT_COLOR", "POINT")
    rgba = np.concatenate([rgb, np.ones((len(rgb), 1), np.float32)], axis=1).astype(np.float32)
    attr.data.foreach_set("color", rgba.ravel())
    nt = mat.node_tree
    bsdf = next(n for n in nt.nodes if n.type == "BSDF_PRINCIPLED")
    col = nt.nodes.new("ShaderNodeAttribute")
    col.attribute_name = name
    nt.links.new(col.outputs["Color"], bsdf.inputs["Base Color"])


def _default_material():
    from sunlit.scene.description import Material
    return Material()
