"""The world: the SPEC-equirect envmap looked up with (z, -x, -y) of the world
(OpenCV camera) direction, which lights the camera-space world in SPEC's axes,
or a :class:`sunlit.scene.GradientSky`. In a Z-up world (see
:mod:`.frame`) the envmap is turned with a Mapping node, as an artist turns an
HDRI: the lookup vector is (z, -x, -y) of the camera-space direction."""
from __future__ import annotations

from pathlib import Path

import mathutils
import numpy as np

from sunlit.render.cycles.arrays import image_from_array
from sunlit.render.cycles.frame import camera_from_world_rotation

# (x, y, z) -> (z, -x, -y): camera-space direction -> Blender's Environment Texture lookup vector
SPEC_TO_ENVIRONMENT = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def envmap_lookup(nt, vector_socket, image):
    """An Environment Texture of ``image`` looked up along a world (OpenCV
    camera) direction with the (z, -x, -y) swizzle of :func:`set_world_envmap`."""
    sep = nt.nodes.new("ShaderNodeSeparateXYZ")
    comb = nt.nodes.new("ShaderNodeCombineXYZ")
    negx = nt.nodes.new("ShaderNodeMath")
    negy = nt.nodes.new("ShaderNodeMath")
    for node in (negx, negy):
        node.operation = "MULTIPLY"
        node.inputs[1].default_value = -1.0
    env = nt.nodes.new("ShaderNodeTexEnvironment")
    env.image = image
    env.interpolation = "Linear"
    nt.links.new(vector_socket, sep.inputs[0])
    nt.links.new(sep.outputs["Z"], comb.inputs["X"])
    nt.links.new(sep.outputs["X"], negx.inputs[0])
    nt.links.new(negx.outputs[0], comb.inputs["Y"])
    nt.links.new(sep.outputs["Y"], negy.inputs[0])
    nt.links.new(negy.outputs[0], comb.inputs["Z"])
    nt.links.new(comb.outputs[0], env.inputs["Vector"])
    return env


def set_world_envmap(sc, envmap, tmpdir: Path):
    """World = the SPEC-equirect envmap, looked up with (z, -x, -y) of the
    world direction (tests/render/test_cycles.py checks the axes)."""
    nt = sc.world.node_tree
    bg = next(n for n in nt.nodes if n.type == "BACKGROUND")
    if envmap is None:
        bg.inputs["Strength"].default_value = 0.0
        return
    img = image_from_array(envmap.radiance, "envmap", tmpdir)
    tc = nt.nodes.new("ShaderNodeTexCoord")
    R = camera_from_world_rotation(sc)
    if R is None:
        env = envmap_lookup(nt, tc.outputs["Generated"], img)
    else:
        env = _turned_envmap(nt, tc.outputs["Generated"], img, SPEC_TO_ENVIRONMENT @ R)
    nt.links.new(env.outputs["Color"], bg.inputs["Color"])
    bg.inputs["Strength"].default_value = float(envmap.strength)


def _turned_envmap(nt, vector_socket, image, rotation):
    """An Environment Texture of ``image`` looked up along ``rotation @ direction``
    (a Mapping node of type Vector: its Euler XYZ rotation is Blender's object rotation)."""
    mapping = nt.nodes.new("ShaderNodeMapping")
    mapping.vector_type = "VECTOR"
    mapping.inputs["Rotation"].default_value = mathutils.Matrix(rotation.tolist()).to_euler("XYZ")
    env = nt.nodes.new("ShaderNodeTexEnvironment")
    env.image = image
    env.interpolation = "Linear"
    nt.links.new(vector_socket, mapping.inputs["Vector"])
    nt.links.new(mapping.outputs["Vector"], env.inputs["Vector"])
    return env


def set_world_sky(sc, sky):
    """World = a :class:`GradientSky`: ground radiance below the horizon,
    sky above, blended linearly over ``direction . up`` in +-blend (world
    directions are camera space)."""
    nt = sc.world.node_tree
    bg = next(n for n in nt.nodes if n.type == "BACKGROUND")
    tc = nt.nodes.new("ShaderNodeTexCoord")
    dot = nt.nodes.new("ShaderNodeVectorMath")
    dot.operation = "DOT_PRODUCT"
    R = camera_from_world_rotation(sc)
    up = np.asarray(sky.up, np.float64) if R is None else R.T @ np.asarray(sky.up, np.float64)
    dot.inputs[1].default_value = tuple(float(x) for x in up)
    ramp = nt.nodes.new("ShaderNodeMapRange")
    ramp.inputs["From Min"].default_value = -sky.blend
    ramp.inputs["From Max"].default_value = sky.blend
    mix = nt.nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    mix.inputs["A"].default_value = (*sky.ground_radiance, 1)
    mix.inputs["B"].default_value = (*sky.sky_radiance, 1)
    nt.links.new(tc.outputs["Generated"], dot.inputs[0])
    nt.links.new(dot.outputs["Value"], ramp.inputs["Value"])
    nt.links.new(ramp.outputs["Result"], mix.inputs["Factor"])
    nt.links.new(mix.outputs["Result"], bg.inputs["Color"])
    bg.inputs["Strength"].default_value = 1.0
