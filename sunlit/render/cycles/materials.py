"""Materials: a :class:`sunlit.scene.Material` as a Principled BSDF (with
the checker, noise or wood-band textures of its base colour), and the empty
node material the emissive near-field surfaces start from."""
from __future__ import annotations

import bpy

from sunlit.render.cycles.foliage import brick_colour, cut_out


def principled_material(name, material):
    """A Principled BSDF material; a :class:`CheckerTexture` or
    :class:`BandsTexture` drives its base colour in object coordinates."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = (*material.base_color, 1.0)
    bsdf.inputs["Roughness"].default_value = material.roughness
    bsdf.inputs["Metallic"].default_value = material.metallic
    bsdf.inputs["Transmission Weight"].default_value = material.transmission
    bsdf.inputs["IOR"].default_value = material.ior
    bsdf.inputs["Specular IOR Level"].default_value = material.specular
    if max(material.emission) > 0:     # strength 1: the colour is the emitted radiance (checked in a render)
        bsdf.inputs["Emission Color"].default_value = (*material.emission, 1.0)
        bsdf.inputs["Emission Strength"].default_value = 1.0
    if material.texture is not None:
        _base_colour_texture(mat.node_tree, bsdf, material.texture)
    if material.alpha is not None:
        cut_out(mat, bsdf, material.alpha)
    return mat


def _base_colour_texture(nt, bsdf, texture):
    """Checker squares, or wood-like bands along y from a distorted wave."""
    from sunlit.scene.description import BrickTexture, CheckerTexture, NoiseTexture
    if isinstance(texture, BrickTexture):
        brick_colour(nt, bsdf, texture)
        return
    tc = nt.nodes.new("ShaderNodeTexCoord")
    if isinstance(texture, CheckerTexture):
        tex = nt.nodes.new("ShaderNodeTexChecker")
        tex.inputs["Color1"].default_value = (*texture.color1, 1)
        tex.inputs["Color2"].default_value = (*texture.color2, 1)
        tex.inputs["Scale"].default_value = 1.0 / texture.square_size   # squares of side 1/scale
        nt.links.new(tc.outputs["Object"], tex.inputs["Vector"])
        nt.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
        return
    if isinstance(texture, NoiseTexture):
        noise = nt.nodes.new("ShaderNodeTexNoise")
        noise.inputs["Scale"].default_value = 1.0 / texture.scale_size
        noise.inputs["Detail"].default_value = texture.detail
        mix = nt.nodes.new("ShaderNodeMix")
        mix.data_type = "RGBA"
        mix.inputs["A"].default_value = (*texture.color1, 1)
        mix.inputs["B"].default_value = (*texture.color2, 1)
        stretch = nt.nodes.new("ShaderNodeMapRange")      # noise Fac is about 0.5 +- 0.15: full contrast
        stretch.clamp = True
        stretch.inputs["From Min"].default_value = 0.3
        stretch.inputs["From Max"].default_value = 0.7
        nt.links.new(tc.outputs["Object"], noise.inputs["Vector"])
        nt.links.new(noise.outputs["Fac"], stretch.inputs["Value"])
        nt.links.new(stretch.outputs["Result"], mix.inputs["Factor"])
        nt.links.new(mix.outputs["Result"], bsdf.inputs["Base Color"])
        return
    wave = nt.nodes.new("ShaderNodeTexWave")
    wave.wave_type = "BANDS"
    wave.bands_direction = "Y"
    wave.inputs["Scale"].default_value = 1.0 / texture.band_size
    wave.inputs["Distortion"].default_value = texture.distortion
    wave.inputs["Detail"].default_value = texture.detail
    mix = nt.nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    mix.inputs["A"].default_value = (*texture.color1, 1)
    mix.inputs["B"].default_value = (*texture.color2, 1)
    nt.links.new(tc.outputs["Object"], wave.inputs["Vector"])
    nt.links.new(wave.outputs["Fac"], mix.inputs["Factor"])
    nt.links.new(mix.outputs["Result"], bsdf.inputs["Base Color"])


def empty_material(name):
    """A node material with only its output node: ``(material, node_tree, output)``."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    for n in list(nt.nodes):
        if n.type != "OUTPUT_MATERIAL":
            nt.nodes.remove(n)
    return mat, nt, next(n for n in nt.nodes if n.type == "OUTPUT_MATERIAL")
