"""The .blend hand-off: the insertion scene saved for Blender 5 with every
image packed and a compositor node tree giving the composite sunlit writes
(:func:`save_blend`, :func:`add_photo_compositor`), a .blend rendered with
its own settings (:func:`render_blend`), and one seen from a second camera beside
the photo's (:func:`render_blend_overview`: its Z-up world drawn as a diagram).
Also :func:`save_open_scene`, the scene as it is in Blender now, saved as is."""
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


def save_open_scene(path) -> None:
    """Save the scene open in Blender now as a .blend, unchanged (a measurement's copy of what was
    about to be rendered)."""
    with quiet_blender():
        bpy.ops.wm.save_as_mainfile(filepath=str(path))


def _emission(name, rgb, strength=1.0):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    nt = m.node_tree
    nt.nodes.clear()
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (*rgb, 1.0)
    em.inputs["Strength"].default_value = strength
    nt.links.new(em.outputs[0], nt.nodes.new("ShaderNodeOutputMaterial").inputs["Surface"])
    return m


def _wire(name, verts, edges, rgb, thickness):
    """Line segments as thin solids: each edge a degenerate quad under a Wireframe modifier (Cycles
    renders no bare edges)."""
    V, F = [], []
    for a, b in edges:
        k = len(V)
        V += [verts[a], verts[b], verts[b], verts[a]]
        F.append((k, k + 1, k + 2, k + 3))
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(v) for v in V], [], F)
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    mod = ob.modifiers.new("wire", "WIREFRAME")
    mod.thickness, mod.use_replace = thickness, True
    ob.data.materials.append(_emission(name, rgb, 2.0))
    ob.visible_shadow = False
    return ob


def render_blend_overview(path, output, width: int = 512, height: int = 384, samples: int = 32) -> dict:
    """Open the .blend :func:`save_blend` wrote and render it from a second camera beside the photo's,
    as a diagram of its world: the ground (the proxy plane, grey, no longer a shadow catcher) with a
    0.5 m grid at z = 0, the world axes at the object's foot (X red, Y green, Z blue), the photo's
    camera as a yellow frustum from its centre (a ball) with a line down to its foot, the object and
    the scene's geometry textured with the photo. The additions stay in memory; the file is not
    changed. Returns what Blender's data says: the camera's height, lens and shift, the ground's
    largest ``|z|``."""
    from mathutils import Vector
    with quiet_blender():
        bpy.ops.wm.open_mainfile(filepath=str(path))
    sc = bpy.context.scene
    cam = sc.camera
    plane = bpy.data.objects["proxy_plane"]
    ground = np.array([tuple(plane.matrix_world @ v.co) for v in plane.data.vertices])
    facts = {"camera_height_m": round(cam.matrix_world.translation.z, 4), "lens_mm": round(cam.data.lens, 3),
             "shift": [round(cam.data.shift_x, 4), round(cam.data.shift_y, 4)],
             "ground_z_max_abs": float(np.abs(ground[:, 2]).max())}
    for ob in sc.objects:
        if ob.name == "backdrop":
            ob.visible_camera = True
        if ob.name == "room_box":           # the envmap's room still lights the scene, unseen
            ob.visible_camera = False
    plane.is_shadow_catcher = False         # from another camera the catcher shows nothing: grey
    plane.data.materials.clear()
    plane.data.materials.append(_emission("ground_grey", (0.22, 0.22, 0.24)))
    xs, ys = np.arange(-2.0, 2.01, 0.5), np.arange(-3.0, 2.01, 0.5)
    verts, edges = [], []
    for a, b in [((x, ys[0]), (x, ys[-1])) for x in xs] + [((xs[0], y), (xs[-1], y)) for y in ys]:
        edges.append((len(verts), len(verts) + 1))
        verts += [(*a, 0.002), (*b, 0.002)]
    _wire("grid_z0", verts, edges, (0.9, 0.9, 0.9), 0.008)
    for axis, rgb in ((0, (1, 0.1, 0.1)), (1, (0.1, 1, 0.1)), (2, (0.2, 0.4, 1))):
        tip = [0.0, 0.0, 0.0]
        tip[axis] = 0.6
        _wire(f"axis_{'xyz'[axis]}", [(0, 0, 0.004), tuple(tip)], [(0, 1)], rgb, 0.025)
    c = cam.matrix_world.translation
    frame = [cam.matrix_world @ (v * 1.2) for v in cam.data.view_frame(scene=sc)]    # 1.2 m deep
    _wire("photo_camera", [tuple(c)] + [tuple(v) for v in frame] + [(c.x, c.y, 0.0)],
          [(0, 1), (0, 2), (0, 3), (0, 4), (1, 2), (2, 3), (3, 4), (4, 1), (0, 5)], (1, 0.85, 0.1), 0.015)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.06, location=c)
    bpy.context.object.data.materials.append(_emission("camera_centre", (1, 0.85, 0.1), 2.0))
    view = bpy.data.objects.new("overview", bpy.data.cameras.new("overview"))
    sc.collection.objects.link(view)
    view.data.lens = 24
    target = Vector((0.0, -1.1, 0.6))
    a = np.radians(-75)
    view.location = target + Vector((4.2 * np.sin(a), -4.2 * np.cos(a), 1.3))
    view.rotation_euler = (target - view.location).to_track_quat("-Z", "Y").to_euler()
    sc.camera = view
    sc.render.film_transparent, sc.render.use_compositing, sc.render.use_border = False, False, False
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = width, height, 100
    sc.cycles.samples = samples
    sc.render.image_settings.file_format = "PNG"
    sc.render.filepath = str(output)
    with exit_on_signal(), quiet_blender():
        bpy.ops.render.render(write_still=True)
    return facts
