"""Foliage and facade nodes: a :class:`sunlit.scene.LeafMask` as a leaf-alpha cut-out (a Transparent BSDF
between the leaves, mixed by the mask the description evaluates in numpy too) and a
:class:`sunlit.scene.BrickTexture` as Blender's brick texture in one of the object's planes.

Sun shadows through the cut-out are Cycles' transparent shadows: a shadow ray passes the transparent part
and stops at a leaf, so the sun-only render (``shading_sun``) counts every leaf's shadow; the depth and
normal passes take the first surface with alpha at least 0.5 (the view layer's alpha threshold), the leaf
or what lies behind it."""
from __future__ import annotations

#: Transparent surfaces a ray may cross (Blender's default 8 is less than the cards of a dense canopy).
TRANSPARENT_BOUNCES = 64


def _math(nt, op, a, b=None):
    n = nt.nodes.new("ShaderNodeMath")
    n.operation = op
    for i, x in enumerate((a, b)):
        if x is None:
            continue
        if isinstance(x, (int, float)):
            n.inputs[i].default_value = float(x)
        else:
            nt.links.new(x, n.inputs[i])
    return n.outputs[0]


def _dot(nt, vec, axis):
    n = nt.nodes.new("ShaderNodeVectorMath")
    n.operation = "DOT_PRODUCT"
    nt.links.new(vec, n.inputs[0])
    n.inputs[1].default_value = tuple(float(x) for x in axis)
    return n.outputs["Value"]


def leaf_alpha(nt, mask):
    """The node output (0 or 1) of ``mask`` at the shading point (object coordinates): per lattice,
    ``((c fu + s fv) / a)^2 + ((-s fu + c fv) / b)^2 < 1`` with ``fu = frac(u / cell + du) - 0.5``."""
    tc = nt.nodes.new("ShaderNodeTexCoord")
    sub = nt.nodes.new("ShaderNodeVectorMath")
    sub.operation = "SUBTRACT"
    nt.links.new(tc.outputs["Object"], sub.inputs[0])
    sub.inputs[1].default_value = tuple(float(x) for x in mask.origin)
    u = _math(nt, "DIVIDE", _dot(nt, sub.outputs[0], mask.axis_u), mask.cell)
    v = _math(nt, "DIVIDE", _dot(nt, sub.outputs[0], mask.axis_v), mask.cell)
    a, b = mask.semi_axes
    out = None
    for (du, dv), c, s in mask.lattices():
        # Blender's FRACT is x - floor(x), as numpy's mod 1
        fu = _math(nt, "SUBTRACT", _math(nt, "FRACT", _math(nt, "ADD", u, du)), 0.5)
        fv = _math(nt, "SUBTRACT", _math(nt, "FRACT", _math(nt, "ADD", v, dv)), 0.5)
        r1 = _math(nt, "ADD", _math(nt, "MULTIPLY", fu, c / a), _math(nt, "MULTIPLY", fv, s / a))
        r2 = _math(nt, "ADD", _math(nt, "MULTIPLY", fu, -s / b), _math(nt, "MULTIPLY", fv, c / b))
        q = _math(nt, "ADD", _math(nt, "MULTIPLY", r1, r1), _math(nt, "MULTIPLY", r2, r2))
        inside = _math(nt, "LESS_THAN", q, 1.0)
        out = inside if out is None else _math(nt, "MAXIMUM", out, inside)
    return out


def cut_out(mat, bsdf, mask):
    """Replace the material's output by Mix(Transparent, ``bsdf``) with the leaf alpha as its factor."""
    nt = mat.node_tree
    output = next(n for n in nt.nodes if n.type == "OUTPUT_MATERIAL")
    transparent = nt.nodes.new("ShaderNodeBsdfTransparent")
    mix = nt.nodes.new("ShaderNodeMixShader")
    nt.links.new(leaf_alpha(nt, mask), mix.inputs["Fac"])
    nt.links.new(transparent.outputs[0], mix.inputs[1])
    nt.links.new(bsdf.outputs[0], mix.inputs[2])
    nt.links.new(mix.outputs[0], output.inputs["Surface"])


def brick_colour(nt, bsdf, texture):
    """Blender's brick texture in ``texture.plane`` of the object coordinates, as the base colour."""
    tc = nt.nodes.new("ShaderNodeTexCoord")
    sep = nt.nodes.new("ShaderNodeSeparateXYZ")
    comb = nt.nodes.new("ShaderNodeCombineXYZ")
    nt.links.new(tc.outputs["Object"], sep.inputs[0])
    first, second = {"xy": ("X", "Y"), "xz": ("X", "Z"), "yz": ("Y", "Z")}[texture.plane]
    nt.links.new(sep.outputs[first], comb.inputs["X"])
    nt.links.new(sep.outputs[second], comb.inputs["Y"])
    brick = nt.nodes.new("ShaderNodeTexBrick")
    brick.offset = 0.5
    brick.inputs["Color1"].default_value = (*texture.color1, 1)
    brick.inputs["Color2"].default_value = (*texture.color2, 1)
    brick.inputs["Mortar"].default_value = (*texture.mortar, 1)
    brick.inputs["Scale"].default_value = 1.0
    brick.inputs["Mortar Size"].default_value = texture.mortar_size
    brick.inputs["Brick Width"].default_value = texture.brick_width
    brick.inputs["Row Height"].default_value = texture.row_height
    nt.links.new(comb.outputs[0], brick.inputs["Vector"])
    nt.links.new(brick.outputs["Color"], bsdf.inputs["Base Color"])
