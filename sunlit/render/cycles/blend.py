"""The .blend hand-off: the insertion scene saved for Blender 5 with every
image packed and a compositor node tree giving the composite sunlit writes
(:func:`save_blend`, :func:`add_photo_compositor`), and a .blend rendered with
its own settings (:func:`render_blend`)."""
from __future__ import annotations

import os
from pathlib import Path

import bpy
import numpy as np

from sunlit.errors import ParameterError
from sunlit.io.atomic import exit_on_signal
from sunlit.render.cycles.arrays import image_from_array
from sunlit.render.cycles.frame import world_from_camera
from sunlit.render.cycles.scene import build_scene
from sunlit.render.cycles.session import quiet_blender, render_folder, reset_scene


def _node(ng, kind, **props):
    n = ng.nodes.new(kind)
    for k, v in props.items():
        setattr(n, k, v)
    return n


def _vector_op(ng, op, a, b):
    """``a op b`` per channel; ``a``/``b`` are sockets or 3-tuples."""
    n = _node(ng, "ShaderNodeVectorMath", operation=op)
    for sock, x in zip(n.inputs[:2], (a, b)):
        if isinstance(x, tuple):
            sock.default_value = x
        else:
            ng.links.new(x, sock)
    return n.outputs["Vector"]


def _mix(ng, factor, a, b):
    """``a + factor (b - a)`` (a factor socket, vector sockets or 3-tuples)."""
    return _vector_op(ng, "ADD", a, _vector_op(ng, "MULTIPLY", _vector_op(ng, "SUBTRACT", b, a), _scalar3(ng, factor)))


def _scalar3(ng, socket):
    """A float socket as (s, s, s)."""
    n = _node(ng, "ShaderNodeCombineXYZ")
    for i in range(3):
        ng.links.new(socket, n.inputs[i])
    return n.outputs["Vector"]


def _math(ng, op, a, b):
    n = _node(ng, "ShaderNodeMath", operation=op)
    for sock, x in zip(n.inputs[:2], (a, b)):
        if isinstance(x, (int, float)):
            sock.default_value = float(x)
        else:
            ng.links.new(x, sock)
    return n.outputs["Value"]


def _weight_image(ng, array, name, tmpdir):
    """A single-channel weight / depth map as an image node's value (non-colour data)."""
    a = np.nan_to_num(np.asarray(array, np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    img = image_from_array(np.repeat(a[..., None], 3, axis=2), name, tmpdir)
    img.colorspace_settings.name = "Non-Color"
    node = _node(ng, "CompositorNodeImage")
    node.image = img
    sep = _node(ng, "CompositorNodeSeparateColor")
    ng.links.new(node.outputs["Image"], sep.inputs["Image"])
    return sep.outputs["Red"]


def add_photo_compositor(sc, comp, tmpdir: Path):
    """The compositor node tree of :class:`sunlit.scene.PhotoComposite` (Eq. 19
    with the shadow-catcher pass, the shadow refinement's ratio, the receiver
    and the depth test), so that rendering the saved .blend gives the composite
    sunlit writes. Blender 5 compositing is a node group assigned to the scene
    whose Group Output "Image" is the render result. The depth test compares
    the depth map with the camera-space z of the Position pass (world
    positions; see :mod:`.frame`)."""
    ng = bpy.data.node_groups.new("sunlit composite", "CompositorNodeTree")
    ng.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
    sc.compositing_node_group = ng
    rl = _node(ng, "CompositorNodeRLayers")
    rl.scene = sc
    photo = _node(ng, "CompositorNodeImage")
    photo.image = image_from_array(comp.photo, "photo", tmpdir)
    H, W = comp.photo.shape[:2]
    ones = np.ones((H, W), np.float32)
    R = _vector_op(ng, "MAXIMUM", rl.outputs["Shadow Catcher"], (0.0, 0.0, 0.0))
    k = tuple(float(x) for x in np.broadcast_to(np.asarray(comp.k, float), 3))
    if comp.lit is not None and k != (1.0, 1.0, 1.0):
        Rk = _vector_op(ng, "MULTIPLY", _vector_op(ng, "SUBTRACT", (1.0, 1.0, 1.0), R), k)
        Rk = _vector_op(ng, "MAXIMUM", _vector_op(ng, "MINIMUM", _vector_op(ng, "SUBTRACT", (1.0, 1.0, 1.0), Rk),
                                                  (1.0, 1.0, 1.0)), (0.0, 0.0, 0.0))
        R = _mix(ng, _weight_image(ng, comp.lit, "refine_lit", tmpdir), R, Rk)
    receiver = ones if comp.receiver is None else comp.receiver
    R = _mix(ng, _weight_image(ng, receiver, "receiver", tmpdir), (1.0, 1.0, 1.0), R)
    if comp.depth is not None:
        d = _weight_image(ng, comp.depth, "depth", tmpdir)
        z = _camera_z(sc, ng, rl.outputs["Position"])
        hidden = _math(ng, "MULTIPLY", _math(ng, "GREATER_THAN", d, 0.0),
                       _math(ng, "LESS_THAN", d, _math(ng, "MULTIPLY", z, 0.99)))
        v = _math(ng, "SUBTRACT", 1.0, hidden)
    else:
        v = _math(ng, "ADD", 0.0, 1.0)
    obj = _vector_op(ng, "MULTIPLY", rl.outputs["Image"], _scalar3(ng, v))
    keep = _math(ng, "SUBTRACT", 1.0, _math(ng, "MULTIPLY", rl.outputs["Alpha"], v))
    back = _vector_op(ng, "MULTIPLY", _vector_op(ng, "MULTIPLY", photo.outputs["Image"], R), _scalar3(ng, keep))
    out = _node(ng, "NodeGroupOutput")
    ng.links.new(_vector_op(ng, "ADD", obj, back), out.inputs[0])
    return ng


def _camera_z(sc, ng, position):
    """The camera-space z (depth along the optical axis) of a world ``position`` socket."""
    M = world_from_camera(sc)
    if M is None:
        sep = _node(ng, "ShaderNodeSeparateXYZ")
        ng.links.new(position, sep.inputs[0])
        return sep.outputs["Z"]
    C = np.linalg.inv(M)          # camera_from_world; z_cam = C[2, :3] . P + C[2, 3]
    dot = _node(ng, "ShaderNodeVectorMath", operation="DOT_PRODUCT")
    ng.links.new(position, dot.inputs[0])
    dot.inputs[1].default_value = tuple(float(x) for x in C[2, :3])
    return _math(ng, "ADD", dot.outputs["Value"], float(C[2, 3]))


def save_blend(scene, path, tmpdir: str | os.PathLike | None = None) -> None:
    """The insertion scene as a .blend for Blender 5: the Cycles scene
    :func:`build_scene` makes (camera with the photo's intrinsics, proxy plane
    as shadow catcher with its albedo, sunlight map light, envmap world,
    object and materials, render settings), the full frame (a region render is
    turned off), the photo as the camera's background image, and the
    compositor of ``scene.composite`` (:func:`add_photo_compositor`), every
    image packed into the file. Rendering it (F12, or :func:`render_blend`)
    gives the composite.

    The world is the one an artist expects (:func:`sunlit.geometry.plane.z_up_frame`):
    Z up, metric (the scene's units), the ground (the proxy plane) at z = 0
    with the origin where the object stands, the camera above it at its
    height, +Y the camera's view along the ground; the envmap turned with it
    by a Mapping node. The scene's ``sunlit_world_from_camera`` holds the
    4 x 4 camera-space (OpenCV) -> world matrix, row-major."""
    from sunlit.geometry.plane import Plane, z_up_frame
    path = Path(path)
    M = scene.world_from_camera
    if M is None and scene.plane is not None:
        M = z_up_frame(Plane(scene.plane.point, scene.plane.normal))
    with render_folder(tmpdir) as td:
        sc = reset_scene()
        stretched = build_scene(sc, scene, td, world_from_camera=M)
        sc.unit_settings.system = "METRIC"
        sc.unit_settings.scale_length = 1.0
        if M is not None:
            sc["sunlit_world_from_camera"] = [float(x) for x in M.ravel()]
        if stretched:
            raise ParameterError("--blend needs square pixels (fx = fy in the camera): Blender's pixel aspect "
                                 "is not used for the hand-off")
        sc.render.use_border = False
        sc.render.use_crop_to_border = False
        sc.render.use_compositing = True
        ims = sc.render.image_settings
        ims.media_type = "IMAGE"
        ims.file_format = "PNG"
        ims.color_mode = "RGB"
        ims.color_depth = "8"
        sc.render.filepath = f"//{path.stem}.render.png"
        if scene.composite is not None:
            add_photo_compositor(sc, scene.composite, td)
            cam = sc.camera.data
            bg = cam.background_images.new()
            bg.image = bpy.data.images["photo"]
            cam.show_background_images = True
        with quiet_blender():
            bpy.ops.file.pack_all()
            bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True, compress=True, check_existing=False)


def render_blend(path, output) -> None:
    """Open a .blend and render its scene with its own settings (compositor
    included) to ``output`` (PNG): what pressing F12 and saving the result does."""
    with quiet_blender():
        bpy.ops.wm.open_mainfile(filepath=str(path))
    sc = bpy.context.scene
    sc.render.filepath = str(output)
    with exit_on_signal(), quiet_blender():
        bpy.ops.render.render(write_still=True)
