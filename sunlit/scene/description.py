"""The renderer-agnostic scene description (no Blender here).

A :class:`Scene` is what :func:`sunlit.render.render_scene` turns into a Cycles
scene: a camera (pinhole or equirectangular panorama), virtual objects, the
proxy plane, an environment (envmap or gradient sky), the sunlight map
(projective-shading paper §3.2.1), a sun, lamps and portals, and render
settings. Synthetic ground-truth scenes (benchmark rooms, the demo) add
*scenery*: real surfaces given as inline meshes with Lambertian or
procedurally textured materials. All positions and directions are in camera
(= world) space, OpenCV axes; light directions point from the surface towards
the light (SPEC).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sunlit.errors import ParameterError
from sunlit.geometry.camera import Camera
from sunlit.geometry.directions import unit_vector
from sunlit.geometry.placement import Placement
from sunlit.validate import MAX_SAMPLES, check_number


def _rgb(c) -> np.ndarray:
    c = np.asarray(c, dtype=np.float64).reshape(-1)
    if c.size == 1:
        c = np.repeat(c, 3)
    return c[:3]


@dataclass
class CheckerTexture:
    """A two-colour checkerboard in object coordinates (squares of side
    ``square_size`` scene units), as a base colour."""

    color1: tuple
    color2: tuple
    square_size: float = 0.5


@dataclass
class BandsTexture:
    """Wood-like bands along the object's y axis (period ``band_size`` scene
    units), distorted by noise (``distortion``, ``detail``), mixing two
    colours: a procedural base colour in object coordinates."""

    color1: tuple
    color2: tuple
    band_size: float = 0.5
    distortion: float = 6.0
    detail: float = 2.0


@dataclass
class NoiseTexture:
    """Stone-like fractal noise mixing two colours, in object coordinates
    (features of about ``scale_size`` scene units, ``detail`` octaves): a
    base colour with texture everywhere, which feature matching needs."""

    color1: tuple
    color2: tuple
    scale_size: float = 0.1
    detail: float = 6.0


@dataclass
class BrickTexture:
    """Bricks or paving stones in mortar, in the object's ``plane`` ("xy": a floor's paving, "xz" or "yz": a
    facade's bricks): rows ``row_height`` scene units high of bricks ``brick_width`` wide, alternately offset
    by half a brick, each brick's colour between ``color1`` and ``color2``; joints ``mortar_size`` wide."""

    color1: tuple
    color2: tuple
    mortar: tuple = (0.55, 0.53, 0.50)
    brick_width: float = 0.25
    row_height: float = 0.08
    mortar_size: float = 0.01
    plane: str = "xz"

    def __post_init__(self):
        if self.plane not in ("xy", "xz", "yz"):
            raise ParameterError(f"a brick texture's plane must be xy, xz or yz, got {self.plane!r}")


@dataclass
class LeafMask:
    """A leaf-alpha texture on a foliage card: opaque (alpha 1) inside leaves, transparent between them.

    The card's plane through ``origin`` is spanned by the orthonormal ``axis_u``, ``axis_v`` (object
    coordinates); in its coordinates ``(u, v) / cell`` the leaves are ellipses of semi-axes ``semi_axes``
    (in cells) turned by ``angles_deg[k]``, one per lattice cell, on two lattices, the second shifted by
    ``offset`` cells. :meth:`alpha` evaluates the same mask in numpy as the renderer's nodes, so a test can
    trace a sun ray through the card and know whether it meets a leaf."""

    origin: tuple
    axis_u: tuple
    axis_v: tuple
    cell: float = 0.2
    semi_axes: tuple = (0.45, 0.3)
    angles_deg: tuple = (35.0, -55.0)
    offset: tuple = (0.5, 0.5)

    def lattices(self):
        """Per lattice: (shift in cells (du, dv), cos, sin of its leaves' angle)."""
        out = []
        for k, ang in enumerate(self.angles_deg):
            a = np.radians(ang)
            out.append(((k * self.offset[0], k * self.offset[1]), float(np.cos(a)), float(np.sin(a))))
        return out

    def alpha(self, points) -> np.ndarray:
        """Whether each point (..., 3; object coordinates, on the card's plane) lies on a leaf."""
        d = np.asarray(points, np.float64) - np.asarray(self.origin, np.float64)
        u = d @ np.asarray(self.axis_u, np.float64) / self.cell
        v = d @ np.asarray(self.axis_v, np.float64) / self.cell
        a, b = self.semi_axes
        on = np.zeros(u.shape, bool)
        for (du, dv), c, s in self.lattices():
            fu = np.mod(u + du, 1.0) - 0.5
            fv = np.mod(v + dv, 1.0) - 0.5
            r1, r2 = c * fu + s * fv, -s * fu + c * fv
            on |= (r1 / a) ** 2 + (r2 / b) ** 2 < 1.0
        return on


@dataclass
class Material:
    """Principled BSDF parameters (Blender / glTF metallic-roughness model)."""

    base_color: tuple = (0.8, 0.8, 0.8)   # linear RGB albedo
    roughness: float = 0.5
    metallic: float = 0.0
    transmission: float = 0.0
    ior: float = 1.45
    specular: float = 0.5          # Principled "Specular IOR Level"; 0 = Lambertian diffuse
    texture: CheckerTexture | BandsTexture | NoiseTexture | BrickTexture | None = None   # replaces base_color
    alpha: LeafMask | None = None       # a leaf-alpha cut-out: transparent (a Transparent BSDF) between the leaves
    emission: tuple = (0.0, 0.0, 0.0)   # emitted radiance (linear RGB, the envmap's units); > 0 makes a light

    def __post_init__(self):
        self.base_color = tuple(check_number("--albedo", x, 0, 1) for x in _rgb(self.base_color))
        self.emission = tuple(check_number("emission", x, 0, 1e9) for x in _rgb(self.emission))
        for name in ("roughness", "metallic", "transmission", "specular"):
            setattr(self, name, check_number(f"--{name}", getattr(self, name), 0, 1))
        self.ior = check_number("ior", self.ior, 1, 5)


@dataclass
class Mesh:
    """An inline polygon mesh: ``vertices`` (N x 3) and ``faces``, each a
    sequence of vertex indices (triangles or quads), counter-clockwise seen
    from the side the face's normal points to."""

    vertices: np.ndarray
    faces: list

    def __post_init__(self):
        self.vertices = np.asarray(self.vertices, dtype=np.float64).reshape(-1, 3)
        self.faces = [tuple(int(i) for i in f) for f in self.faces]
        n = len(self.vertices)
        if not self.faces or any(len(f) < 3 or min(f) < 0 or max(f) >= n for f in self.faces):
            raise ParameterError(f"mesh faces must index its {n} vertices, three or more each")
        if not np.all(np.isfinite(self.vertices)):
            raise ParameterError("mesh vertices must be finite")


@dataclass
class SceneObject:
    """A mesh placed in the scene: a file (``mesh_path``) or an inline
    :class:`Mesh` (``mesh``), placed by ``placement`` or ``transform``
    (mesh frame -> world).

    ``material=None`` keeps the file's own materials (glTF PBR honoured); a
    :class:`Material` replaces them all.
    """

    mesh_path: Path | None = None
    placement: Placement | None = None
    transform: np.ndarray | None = None   # 4x4 mesh-file -> world, if no placement
    material: Material | None = None
    mesh: Mesh | None = None
    pass_index: int = 1                   # the Object Index pass value (>= 1: a virtual object)

    def __post_init__(self):
        if (self.mesh_path is None) == (self.mesh is None):
            raise ParameterError("a scene object needs exactly one of mesh_path and mesh")
        if self.mesh_path is not None:
            self.mesh_path = Path(self.mesh_path)
        if self.transform is not None:
            self.transform = np.asarray(self.transform, dtype=np.float64).reshape(4, 4)


@dataclass
class ProxyPlane:
    """The plane that receives the object's shadow and bounces light onto it.

    ``albedo`` is a constant RGB or an H x W x 3 image seen from the camera
    (projected onto the plane along camera rays). ``shadow_catcher`` renders it
    as a Cycles shadow catcher so the compositor gets the with/without-object
    ratio in one render. ``radiance`` (optional, the photo projected like the
    albedo) is what glossy and transmission rays see where they hit the
    plane - the real ground in a metal or glass object - while camera and
    diffuse rays see the lit albedo. With ``radiance_beyond`` (a
    :class:`SunlightMap`) they see it only beyond the rectangle that map
    lights (its inner ``radiance_inset`` part): near the object the lit plane,
    with the object's own shadow and the light it bounces, far away the
    real ground, which the sunlight map does not reach. ``radiance_valid``
    (H x W bool) limits it to the pixels that show the plane (not a post
    standing on it); rays that bounced diffusely before always see the lit
    plane.
    """

    point: np.ndarray
    normal: np.ndarray
    albedo: object = (0.5, 0.5, 0.5)
    half_size: float = 1000.0
    shadow_catcher: bool = True
    radiance: np.ndarray | None = None   # H x W x 3 photo: what glossy / transmission rays see on the plane
    radiance_beyond: object | None = None   # SunlightMap: the photo only outside the patch it lights
    radiance_valid: np.ndarray | None = None  # H x W bool: where the photo shows the plane (elsewhere: the lit plane)
    radiance_inset: float = 0.9

    def __post_init__(self):
        self.point = np.asarray(self.point, dtype=np.float64).reshape(3)
        self.normal = unit_vector(self.normal, "plane normal")
        if isinstance(self.albedo, np.ndarray) and self.albedo.ndim == 3:
            self.albedo = np.clip(self.albedo.astype(np.float32), 0.0, 1.0)
        else:
            self.albedo = tuple(float(x) for x in np.clip(_rgb(self.albedo), 0.0, 1.0))


@dataclass
class ShadowCatcher:
    """A real surface given as a mesh (camera space) that catches the objects' shadows: a
    scanned room around inserted objects. Like the proxy plane it hides what lies behind it,
    receives shadows (the render's shadow-catcher ratio) and bounces light onto the objects
    with its Lambertian ``albedo``, and is transparent in the render itself. With
    ``radiance`` (the relit scan's measured radiance per vertex) every ray but the
    camera's sees that radiance instead of a lit surface: the objects are lit by the
    room as it was measured (its inter-reflections included, with parallax), and
    the catcher's own indirect light comes from it too, so the objects' shadows in
    that light are in the shadow-catcher ratio as well.

    ``albedo`` may also be one RGB per mesh vertex (N x 3). With ``catch_only``
    the catcher is seen by camera rays alone: it catches the objects' shadows
    (and the light they bounce onto it) but neither lights, hides nor shadows
    them, whose light the envmap and the sunlight map already hold - the
    depth map's surfaces around an inserted object (:meth:`from_receiver`)."""

    mesh: Mesh
    albedo: object = (0.5, 0.5, 0.5)
    radiance: np.ndarray | None = None   # (N, 3) per vertex: what every ray but the camera's sees
    catch_only: bool = False             # seen by camera rays only (a receiver of the shadows, no scenery)

    def __post_init__(self):
        a = np.asarray(self.albedo, np.float64)
        if a.ndim == 2:
            if a.shape != (len(self.mesh.vertices), 3) or not np.all(np.isfinite(a)):
                raise ParameterError("a shadow catcher's per-vertex albedo needs one finite RGB per mesh vertex")
            self.albedo = np.clip(a, 0.0, 1.0).astype(np.float32)
        else:
            self.albedo = tuple(float(x) for x in np.clip(_rgb(self.albedo), 0.0, 1.0))
        if self.radiance is not None:
            self.radiance = np.asarray(self.radiance, np.float32).reshape(-1, 3)
            if len(self.radiance) != len(self.mesh.vertices) or not np.all(np.isfinite(self.radiance)):
                raise ParameterError("a shadow catcher's radiance needs one finite RGB per mesh vertex")

    @classmethod
    def from_receiver(cls, receiver, albedo=(0.5, 0.5, 0.5)):
        """A catch-only catcher of a :class:`sunlit.geometry.receivers.ReceiverMesh` (the depth map
        around the object), its albedo a constant RGB or an H x W x 3 image seen from the camera,
        read at each vertex's pixel."""
        if isinstance(albedo, np.ndarray) and albedo.ndim == 3:
            cols, rows = receiver.pixels[:, 0], receiver.pixels[:, 1]
            albedo = np.asarray(albedo, np.float32)[rows, cols, :3]
        return cls(mesh=Mesh(receiver.vertices, receiver.triangles.tolist()), albedo=albedo, catch_only=True)


@dataclass
class Backdrop:
    """The visible scene as an emissive mesh (the photo on the depth map's
    surface), seen only by glossy and transmission rays: reflections and
    refractions in the object then show the real scene with parallax instead
    of the envmap at the object's centre. It casts no shadows (the sunlight
    map holds the occlusion) and is invisible to the camera.

    ``points``: H x W x 3 camera-space points (depth map unprojected);
    ``radiance``: H x W x 3 linear photo; ``valid``: H x W bool, pixels to
    mesh (known depth, off the proxy plane, which stands for itself).

    ``room`` (optional, :class:`sunlit.geometry.layout.RoomBox`): the room
    beyond the view, its walls and ceiling emitting the envmap's radiance in
    the direction from ``origin`` (the envmap's viewpoint, the insertion
    point) to the wall point - the envmap given a room's parallax (a
    box-projected envmap). The visible mesh lies just inside it and hides it
    where the photo shows the room; through openings (unknown depth) and
    behind the camera the box is seen. Same ray visibility as the mesh.
    """

    points: np.ndarray
    radiance: np.ndarray
    valid: np.ndarray
    max_depth_jump: float = 0.05     # relative z step that breaks the mesh
    room: object | None = None       # RoomBox
    origin: np.ndarray | None = None  # where the envmap was seen from (camera space)
    # per channel, the room box's radiance over the envmap's: a given envmap scaled to the photo's
    # shading (the calibration, for the diffuse light) shows its own radiance in reflections with 1 / factor
    room_scale: tuple | None = None

    @classmethod
    def from_depth(cls, camera, depth, image, plane, max_width: int = 256, room=None, origin=None):
        """The visible scene off the proxy ``plane``: the depth map
        unprojected (at most ``max_width`` vertices across), textured with
        ``image``, with an optional ``room`` box seen from ``origin``; None
        without depth."""
        import cv2

        from sunlit.geometry.plane import plane_depth_map, plane_receiver_mask
        if depth is None or camera is None:
            return None
        f = min(1.0, max_width / camera.width)
        w, h = max(2, round(camera.width * f)), max(2, round(camera.height * f))
        d = cv2.resize(np.asarray(depth, np.float32), (w, h), interpolation=cv2.INTER_NEAREST)
        cam = camera.scaled(w / camera.width)
        on_plane = plane_receiver_mask(d, plane_depth_map(cam, plane)) > 0
        known = np.isfinite(d) & (d > 0)
        points, valid = cam.points_from_depth(np.where(known, d, 1.0)), known & ~on_plane
        if room is not None:          # its sides where the view sees a wall, the others far
            from sunlit.geometry.layout import seen_room
            room = seen_room(room, points, valid)
        return cls(points=points, radiance=image, valid=valid, room=room,
                   origin=None if origin is None else np.asarray(origin, np.float64).reshape(3))


@dataclass
class Envmap:
    """Equirectangular radiance map in camera space (SPEC), H x W x 3."""

    radiance: np.ndarray
    strength: float = 1.0

    def __post_init__(self):
        self.radiance = np.asarray(self.radiance, dtype=np.float32)
        shape = self.radiance.shape
        if self.radiance.ndim != 3 or abs(shape[1] / max(shape[0], 1) - 2.0) > 0.05:
            raise ParameterError(
                f"envmap must be equirectangular (width = 2 x height), got {shape[1]}x{shape[0]}")


@dataclass
class SunlightMap:
    """The projective-shading sunlight map X = {L_sun, v, t} (§3.2.1).

    A rectangle perpendicular to ``direction`` v (towards the sun) centred at
    ``center`` (the translation t), projecting ``image`` orthographically along
    -v. ``image`` holds shading values (SPEC radiance units): a surface facing
    the light receives irradiance pi * image, i.e. shading = image.

    Image axes: column c runs along ``axis_x``, row r (row 0 at the top) runs
    along -``axis_y`` with ``axis_y = v x axis_x``; the rectangle is
    ``size[0]`` x ``size[1]`` scene units.
    """

    image: np.ndarray
    direction: np.ndarray
    center: np.ndarray
    axis_x: np.ndarray
    size: tuple

    def __post_init__(self):
        self.image = np.asarray(self.image, dtype=np.float32)
        if self.image.ndim == 2:
            self.image = np.repeat(self.image[..., None], 3, axis=2)
        self.direction = unit_vector(self.direction, "sunlight direction")
        self.center = np.asarray(self.center, dtype=np.float64).reshape(3)
        ax = np.asarray(self.axis_x, dtype=np.float64).reshape(3)
        ax = ax - np.dot(ax, self.direction) * self.direction
        self.axis_x = unit_vector(ax, "sunlight map x axis")
        self.size = (float(self.size[0]), float(self.size[1]))

    @property
    def axis_y(self) -> np.ndarray:
        return np.cross(self.direction, self.axis_x)

    @property
    def resolution(self) -> tuple:
        """(width, height) in pixels."""
        return self.image.shape[1], self.image.shape[0]

    def projection_matrix(self) -> np.ndarray:
        """3x4 affine 'sun view' camera: world point -> sunlight-map pixel
        (continuous coordinates, pixel centres at +0.5, as SPEC's images)."""
        w, h = self.resolution
        sx, sy = self.size
        P = np.zeros((3, 4))
        P[0, :3] = self.axis_x * (w / sx)
        P[1, :3] = -self.axis_y * (h / sy)
        P[0, 3] = -np.dot(P[0, :3], self.center) + 0.5 * w
        P[1, 3] = -np.dot(P[1, :3], self.center) + 0.5 * h
        P[2, 3] = 1.0
        return P

    def rotation(self) -> np.ndarray:
        """3x3 whose columns are the light's local x, y, z (= v) axes in world."""
        return np.stack([self.axis_x, self.axis_y, self.direction], axis=1)


@dataclass
class Sun:
    """A distant sun: ``irradiance`` on a surface facing it (SPEC lighting.json)."""

    direction: np.ndarray
    irradiance: tuple = (3.0, 3.0, 3.0)
    angle_deg: float = 0.53

    def __post_init__(self):
        self.direction = unit_vector(self.direction, "sun direction")
        self.irradiance = tuple(float(x) for x in _rgb(self.irradiance))


@dataclass
class PointLight:
    position: np.ndarray
    color: tuple = (1.0, 1.0, 1.0)
    power_w: float = 100.0
    radius: float = 0.05


@dataclass
class SpotLight:
    position: np.ndarray
    direction: np.ndarray          # the way the spot points (light travel)
    color: tuple = (1.0, 1.0, 1.0)
    power_w: float = 100.0
    cone_deg: float = 45.0
    blend: float = 0.15
    radius: float = 0.05


@dataclass
class AreaLight:
    position: np.ndarray
    direction: np.ndarray          # emission direction (light travel)
    size: tuple = (0.5, 0.5)
    color: tuple = (1.0, 1.0, 1.0)
    power_w: float = 100.0


@dataclass
class Portal:
    """A light portal over an opening (a window): no light of its own, it
    tells the renderer where the sky's light comes in (Cycles portals).
    ``direction``: the way light passes through it (into the room);
    ``size``: extents along ``axis_x`` and ``direction x axis_x``."""

    position: np.ndarray
    direction: np.ndarray
    size: tuple = (1.0, 1.0)
    axis_x: np.ndarray | None = None      # None: any axis perpendicular to direction


@dataclass
class GradientSky:
    """A uniform sky above the horizon and a uniform ground below it,
    blended linearly where ``direction . up`` is within +-``blend``."""

    up: np.ndarray
    sky_radiance: tuple = (0.25, 0.35, 0.55)
    ground_radiance: tuple = (0.05, 0.05, 0.05)
    blend: float = 0.05

    def __post_init__(self):
        self.up = unit_vector(self.up, "sky up direction")


#: Physical sky models a :class:`PhysicalSky` can be (the renderer maps them to its own sky textures).
SKY_MODELS = ("preetham", "hosek_wilkie", "single_scattering", "multiple_scattering")


@dataclass
class PhysicalSky:
    """An analytic or simulated clear sky with the sun at ``sun_direction``
    (camera space, unit, above the horizon ``up``): Preetham et al. 1999,
    Hosek & Wilkie 2012 (``turbidity``), or a single / multiple scattering
    atmosphere (Nishita et al. 1993 and its multiple-scattering extension;
    ``air``, ``aerosol``, ``ozone`` densities relative to Earth's,
    ``altitude`` in metres). No sun disk: the sun is a :class:`Sun`. The sky's
    radiance is the model's times ``strength``; below the horizon the models
    give their own ground (``ground_albedo``) or nothing. A renderer turns it
    into an :class:`Envmap` (``sunlit.render.bake_sky``)."""

    model: str
    sun_direction: np.ndarray
    up: np.ndarray
    turbidity: float = 2.5
    ground_albedo: float = 0.3
    strength: float = 1.0
    air: float = 1.0
    aerosol: float = 1.0
    ozone: float = 1.0
    altitude: float = 0.0

    def __post_init__(self):
        if self.model not in SKY_MODELS:
            raise ParameterError(f"sky model must be one of {', '.join(SKY_MODELS)}, got {self.model!r}")
        self.up = unit_vector(self.up, "sky up direction")
        self.sun_direction = unit_vector(self.sun_direction, "sun direction")
        if float(self.sun_direction @ self.up) <= 0.0:
            raise ParameterError("the sun of a physical sky must be above the horizon")
        self.turbidity = check_number("turbidity", self.turbidity, 1.0, 10.0)
        self.ground_albedo = check_number("ground albedo", self.ground_albedo, 0.0, 1.0)
        self.strength = check_number("sky strength", self.strength, 0.0, 1e9)


@dataclass
class PanoramaCamera:
    """An equirectangular camera at ``position`` with SPEC envmap axes
    (centre column forward +z, top row up -y): renders an envmap."""

    position: np.ndarray
    width: int = 256
    height: int = 128


@dataclass
class RenderSettings:
    """How to render. ``transparent_film``: the background is transparent
    (insertion renders: only the object and the shadow catcher's ratio
    matter) or shows the environment (ground-truth photos). ``passes``:
    extra render passes returned by name in ``RenderResult.extra``
    ("position", "normal", "diffuse_color", "diffuse_direct",
    "diffuse_indirect", "object_index": each pixel's SceneObject.pass_index,
    0 elsewhere). ``region``: path-trace only that rectangle (Cycles' border
    render); the passes come back full size, with nothing (no object,
    shadow-catcher ratio 1) outside it. ``device``: where Cycles runs."""

    samples: int = 64
    seed: int = 0
    denoise: bool = True
    max_bounces: int = 8
    threads: int = 0               # 0 = all cores
    transparent_film: bool = True
    passes: tuple = ()
    region: tuple | None = None    # (x0, y0, x1, y1) whole pixels, top-left origin: render only these
    adaptive_threshold: float = 0.0  # > 0: Cycles adaptive sampling stops pixels below this noise
    device: str = "cpu"            # "cpu", "gpu" (CUDA / OptiX; an error without one) or "auto"
    denoise_quality: str = "high"  # OpenImageDenoise: "high" (Blender's default) or "fast" (the studio's previews)

    def __post_init__(self):
        self.samples = check_number("--samples", self.samples, 1, MAX_SAMPLES, integer=True)
        if self.denoise_quality not in ("high", "fast"):
            raise ParameterError(f"--denoise-quality must be high or fast, got {self.denoise_quality!r}")
        self.adaptive_threshold = check_number("adaptive threshold", self.adaptive_threshold, 0, 1)
        if self.device not in ("cpu", "gpu", "auto"):
            raise ParameterError(f"--device must be cpu, gpu or auto, got {self.device!r}")
        if self.region is not None:
            x0, y0, x1, y1 = (int(v) for v in self.region)
            if not (0 <= x0 < x1 and 0 <= y0 < y1):
                raise ParameterError(f"render region {self.region} is empty")
            self.region = (x0, y0, x1, y1)
        unknown = set(self.passes) - set(PASS_NAMES)
        if unknown:
            raise ParameterError(f"unknown render passes {sorted(unknown)}; use {', '.join(PASS_NAMES)}")


@dataclass
class PhotoComposite:
    """How a render joins the photo (outdoor paper Eq. 19 with the shadow-catcher
    ratio), for a renderer that composites by itself (the Blender hand-off)::

        R1 = lit * clip(1 - k (1 - R), 0, 1) + (1 - lit) * R     (shadow refinement, §3.3 step 1)
        R2 = receiver * R1 + (1 - receiver)                       (virtual shadows on the plane only)
        v  = 0 where depth > 0 and depth < 0.99 z_object, else 1  (real surfaces in front)
        out = v C.rgb + (1 - v C.a) photo R2

    the same formula as :func:`sunlit.compositing.differential.composite_shadow_catcher`
    and :func:`sunlit.compositing.shadow_refinement.match_shadow_darkness`.
    ``photo`` is linear RGB (H x W x 3), ``depth`` the scene's camera z (H x W, 0 =
    unknown), ``receiver`` and ``lit`` weights in [0, 1] (H x W), ``k`` one
    factor per channel (1: no refinement)."""

    photo: np.ndarray
    depth: np.ndarray | None = None
    receiver: np.ndarray | None = None
    lit: np.ndarray | None = None
    k: tuple = (1.0, 1.0, 1.0)


#: Extra passes a render can return, and their names in ``RenderResult.extra``.
PASS_NAMES = {"position": "Position", "normal": "Normal", "diffuse_color": "Diffuse Color",
              "diffuse_direct": "Diffuse Direct", "diffuse_indirect": "Diffuse Indirect",
              "object_index": "Object Index"}


@dataclass
class Scene:
    """Everything a render needs. ``objects`` are the virtual objects (their
    coverage is the render's alpha and object mask); ``scenery`` are real
    surfaces of a synthetic scene (rendered, never masked)."""

    camera: Camera | PanoramaCamera
    objects: list = field(default_factory=list)
    plane: ProxyPlane | None = None
    envmap: Envmap | None = None
    sunlight_map: SunlightMap | None = None
    sun: Sun | None = None
    lights: list = field(default_factory=list)
    backdrop: Backdrop | None = None
    settings: RenderSettings = field(default_factory=RenderSettings)
    scenery: list = field(default_factory=list)
    sky: GradientSky | None = None
    catchers: list = field(default_factory=list)     # ShadowCatcher meshes (a scanned room)
    composite: PhotoComposite | None = None          # the photo it is composited into (the .blend hand-off)
    # the rigid 4 x 4 camera space -> world frame the renderer builds the scene in (None: camera space);
    # the passes are the same up to sampling noise, Position returned in camera space
    world_from_camera: np.ndarray | None = None

    def __post_init__(self):
        if self.envmap is not None and self.sky is not None:
            raise ParameterError("a scene has one environment: an envmap or a gradient sky, not both")
