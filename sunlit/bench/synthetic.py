"""Synthetic sunlit scenes with exact ground truth, for ``sunlit demo`` and
the benchmark generator.

A :class:`SyntheticScene` is a room-frame recipe (+Z up): a textured
Lambertian floor, Lambertian boxes (walls, window bars, pergola bars,
furniture) that cast sun shadows, point lamps, window portals, a sun and a
gradient or Perez sky. :func:`room_scene` turns it into the renderer-agnostic
:class:`sunlit.scene.Scene` (the boxes and floor as scenery meshes in camera
space, SPEC axes), and the functions below render it through
:func:`sunlit.render.render_scene` only:

- :func:`render_scene_folder`  the photo and every ground-truth map (a SPEC
  scene folder: depth, normal, albedo, shading, shading_sun, shading_env,
  envmap at the insertion point, lighting.json);
- :func:`render_insertion_ground_truth`  the fully path-traced insertion of
  an object standing on the floor, and its mask.

Ground truth: shading = photo / albedo (Diffuse Direct + Indirect where the
albedo is ~0; radiance units, SPEC), albedo = Diffuse Color;
shading_sun = Diffuse Direct of a render lit by the sun alone with no
bounces; shading_env = shading - shading_sun. All surfaces are Lambertian
(Principled with no specular), so I = A * S.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sunlit.geometry.placement import Placement, placement_matrix
from sunlit.io.scene_folder import SceneFolder
from sunlit.scene.description import (
    BandsTexture,
    BrickTexture,
    CheckerTexture,
    Envmap,
    GradientSky,
    LeafMask,
    Material,
    Mesh,
    NoiseTexture,
    PanoramaCamera,
    PointLight,
    Portal,
    RenderSettings,
    Scene,
    SceneObject,
    Sun,
)


@dataclass
class Box:
    center: tuple
    size: tuple                  # full extents along room x, y, z
    albedo: tuple = (0.6, 0.6, 0.6)
    texture: object = None       # a scene texture (CheckerTexture, BandsTexture, NoiseTexture) instead of albedo
    yaw_deg: float = 0.0         # turned about the vertical through its centre (from +X towards +Y)

    def to_local(self, points) -> np.ndarray:
        """Room-frame points (..., 3) in the box's own frame: centred, its edges along the axes."""
        return self.rotate_to_local(np.asarray(points, np.float64) - np.asarray(self.center, np.float64))

    def rotate_to_local(self, vectors) -> np.ndarray:
        """Room-frame directions (..., 3) in the box's own axes (the inverse of its yaw)."""
        v = np.asarray(vectors, np.float64)
        if not self.yaw_deg:
            return v
        c, s = np.cos(np.radians(self.yaw_deg)), np.sin(np.radians(self.yaw_deg))
        return np.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1], v[..., 2]], axis=-1)

    def rotate_to_room(self, vectors) -> np.ndarray:
        """Directions (..., 3) in the box's own axes, in the room frame."""
        v = np.asarray(vectors, np.float64)
        if not self.yaw_deg:
            return v
        c, s = np.cos(np.radians(self.yaw_deg)), np.sin(np.radians(self.yaw_deg))
        return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1], v[..., 2]], axis=-1)


@dataclass
class Card:
    """A foliage card: the rectangle ``origin + s axis_u + t axis_v`` (0 <= s <= size[0], 0 <= t <= size[1];
    room frame, the axes orthonormal), Lambertian ``albedo`` on its leaves, transparent between them
    (``mask``, a :class:`LeafMask` in the card's own axes)."""
    origin: tuple
    axis_u: tuple
    axis_v: tuple
    size: tuple
    albedo: tuple = (0.15, 0.3, 0.08)
    mask: LeafMask | None = None

    def corners(self) -> np.ndarray:
        o, u, v = (np.asarray(x, float) for x in (self.origin, self.axis_u, self.axis_v))
        return np.array([o, o + self.size[0] * u, o + self.size[0] * u + self.size[1] * v, o + self.size[1] * v])

    def hit(self, origins, dirs):
        """Where each ray ``origins + t dirs`` (t > 0, room frame) meets the card's rectangle: (hits,
        points); a ray parallel to it misses."""
        o, u, v = (np.asarray(x, float) for x in (self.origin, self.axis_u, self.axis_v))
        n = np.cross(u, v)
        dn = np.asarray(dirs, float) @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((o - np.asarray(origins, float)) @ n) / dn
        P = np.asarray(origins, float) + np.nan_to_num(t)[..., None] * dirs
        a, b = (P - o) @ u, (P - o) @ v
        inside = (np.abs(dn) > 1e-9) & (t > 1e-6) & (a >= 0) & (a <= self.size[0]) & (b >= 0) & (b <= self.size[1])
        return inside, P

    def blocks(self, origins, dirs) -> np.ndarray:
        """Whether each ray meets a leaf of the card (its rectangle, and the mask's alpha there)."""
        inside, P = self.hit(origins, dirs)
        return inside & (self.mask.alpha(P) if self.mask is not None else True)


@dataclass
class SyntheticScene:
    width: int = 320
    height: int = 240
    fov_deg: float = 60.0                    # horizontal
    camera_position: tuple = (0.0, -3.0, 1.6)
    camera_pitch_deg: float = -25.0          # negative looks down
    camera_yaw_deg: float = 0.0              # about +Z, 0 looks along +Y
    camera_roll_deg: float = 0.0             # about the viewing axis; positive: the horizon rises to the right
    floor_albedo: tuple = (0.55, 0.42, 0.30)
    floor_albedo2: tuple = (0.30, 0.22, 0.16)   # second checker colour
    floor_checker_size: float = 0.5
    floor_texture: str = "tiles"             # "tiles" (checker), "wood" (bands), "noise" (stone), "paving", "plain"
    boxes: list = field(default_factory=list)
    cards: list = field(default_factory=list)    # foliage cards (:class:`Card`): leaf-alpha cut-outs
    lamps: list = field(default_factory=list)    # [(position_room, power_w, colour)]
    portals: list = field(default_factory=list)  # [(centre_room, size_xy, normal_room)] window portals
    sun_dir_room: tuple | None = None        # overrides elevation/azimuth when given
    sun_elevation_deg: float = 45.0
    sun_azimuth_deg: float = 200.0           # from +X towards +Y
    sun_irradiance: float = 3.0
    sun_color: tuple = (1.0, 1.0, 1.0)       # multiplies sun_irradiance per channel
    sun_angle_deg: float = 0.53
    sky_color: tuple = (0.25, 0.35, 0.55)    # radiance, upper hemisphere
    ground_color: tuple = (0.05, 0.05, 0.05) # radiance below the horizon
    sky_model: str = "gradient"              # "gradient" (sky_color), "perez" (outdoor paper Eq. 7), "image"
    sky_turbidity: float = 2.5               # Perez sky: Preetham turbidity
    sky_zenith: tuple = (0.08, 0.1, 0.14)    # Perez sky: zenith radiance L_z^sky (RGB)
    sky_image: np.ndarray | None = None      # sky_model "image": the world as a SPEC equirect, camera space
    wild: dict | None = None                 # outdoor-wild cases: sky model, clouds, camera response (bench.outdoor)
    draw: dict | None = None                 # what a generator drew beyond these fields (bench.wide: openings, walls)
    insert_point: tuple = (0.0, 1.0, 0.0)    # room frame, on the floor
    envmap_height: float = 0.15              # envmap probe above the floor
    samples: int = 64
    seed: int = 0

    def world_to_camera(self) -> np.ndarray:
        """4x4 room -> OpenCV camera (x right, y down, z forward)."""
        p, y = np.deg2rad(self.camera_pitch_deg), np.deg2rad(self.camera_yaw_deg)
        f = np.array([-np.sin(y) * np.cos(p), np.cos(y) * np.cos(p), np.sin(p)])
        r = np.array([np.cos(y), np.sin(y), 0.0])
        if self.camera_roll_deg:
            ro = np.deg2rad(self.camera_roll_deg)
            r = np.cos(ro) * r + np.sin(ro) * np.cross(f, r)
        d = np.cross(f, r)
        R = np.stack([r, d, f], axis=0)
        M = np.eye(4)
        M[:3, :3] = R
        M[:3, 3] = -R @ np.asarray(self.camera_position, dtype=np.float64)
        return M

    def sun_direction_room(self) -> np.ndarray:
        if self.sun_dir_room is not None:
            d = np.asarray(self.sun_dir_room, dtype=np.float64)
            return d / np.linalg.norm(d)
        e, a = np.deg2rad(self.sun_elevation_deg), np.deg2rad(self.sun_azimuth_deg)
        return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])

    def sun_irradiance_rgb(self) -> np.ndarray:
        return float(self.sun_irradiance) * np.asarray(self.sun_color, dtype=np.float64)

    def up_cam(self) -> np.ndarray:
        """The room's +Z (the ground normal) in camera space."""
        return self.world_to_camera()[:3, :3] @ np.array([0.0, 0.0, 1.0])

    def perez_sky_envmap(self, width: int = 512) -> np.ndarray:
        """The Perez sky (camera space, SPEC equirect) above the horizon and
        ``ground_color`` below it: the world of a ``sky_model="perez"`` scene."""
        from sunlit.lighting.envmap.equirect import equirect_directions
        from sunlit.lighting.sky.perez import sky_envmap
        env = sky_envmap(self.sun_direction_cam(), self.up_cam(), self.sky_zenith,
                         turbidity=self.sky_turbidity, width=width)
        below = equirect_directions(width, width // 2) @ self.up_cam() <= 0
        env[below] = np.asarray(self.ground_color, np.float32)
        return env

    def sun_direction_cam(self) -> np.ndarray:
        return self.world_to_camera()[:3, :3] @ self.sun_direction_room()

    def camera(self):
        """The pinhole camera (SPEC intrinsics) of the photo."""
        from sunlit.geometry.camera import Camera, K_from_fov
        return Camera(K=K_from_fov(self.width, self.height, self.fov_deg),
                      width=self.width, height=self.height)

    def floor_point_room(self, col, row):
        """Room-frame point of the floor (z = 0) seen at pixel centre (col, row),
        or None if that ray does not go down to the floor."""
        M = self.world_to_camera()
        ray = M[:3, :3].T @ self.camera().rays(np.array([[col + 0.5, row + 0.5]]))[0]
        if ray[2] > -1e-3:
            return None
        c = np.asarray(self.camera_position, dtype=np.float64)
        return c + ray * (-c[2] / ray[2])

    def to_cam(self, p) -> np.ndarray:
        M = self.world_to_camera()
        return M[:3, :3] @ np.asarray(p, dtype=np.float64) + M[:3, 3]


def demo_scene(width=320, height=240, samples=32) -> SyntheticScene:
    """A sunlit courtyard: a pergola of bars casts stripes across the spot
    where the demo puts its object, next to a wall and a low bench."""
    bars = [Box(center=(0.0, -0.6 + 0.45 * i, 2.2), size=(4.0, 0.16, 0.12), albedo=(0.5, 0.45, 0.4))
            for i in range(6)]
    posts = [Box(center=(x, 0.5, 1.1), size=(0.12, 0.12, 2.2), albedo=(0.5, 0.45, 0.4))
             for x in (-1.9, 1.9)]
    wall = Box(center=(0.0, 4.0, 1.5), size=(8.0, 0.2, 3.0), albedo=(0.7, 0.68, 0.62))
    bench = Box(center=(-1.2, 1.6, 0.225), size=(0.9, 0.4, 0.45), albedo=(0.35, 0.4, 0.5))
    return SyntheticScene(width=width, height=height, boxes=bars + posts + [wall, bench],
                          camera_position=(0.0, -1.3, 1.5), camera_pitch_deg=-38.0,
                          sun_elevation_deg=55.0, sun_azimuth_deg=250.0,
                          insert_point=(0.1, 1.0, 0.0), samples=samples)


# ---------------------------------------------------------------------------
# The recipe as a scene description
# ---------------------------------------------------------------------------

_BOX_FACES = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]


def box_mesh(center, size, yaw_deg: float = 0.0) -> Mesh:
    """A box (room frame) with outward-facing quads, axis-aligned or turned
    by ``yaw_deg`` about the vertical through its centre. A face whose listed
    order points inwards is reversed keeping its first vertex (as a polygon
    flip does)."""
    c, s = np.asarray(center, float), np.asarray(size, float) / 2
    corners = np.array([s * np.array([x, y, z]) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    v = c + Box(center, size, yaw_deg=yaw_deg).rotate_to_room(corners)
    faces = []
    for f in _BOX_FACES:
        p = v[list(f)]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        faces.append(f if np.dot(p.mean(axis=0) - c, n) >= 0 else (f[0],) + tuple(reversed(f[1:])))
    return Mesh(v, faces)


def lambert(color, texture=None) -> Material:
    """A Lambertian material (Principled, no specular)."""
    return Material(base_color=color, roughness=1.0, specular=0.0, texture=texture)


def paving(color1, color2, slab: float) -> BrickTexture:
    """Paving slabs ``slab`` x 0.7 ``slab`` scene units in dark mortar, on the floor's plane."""
    return BrickTexture(color1, color2, mortar=(0.25, 0.24, 0.22), brick_width=slab, row_height=0.7 * slab,
                        mortar_size=0.02, plane="xy")


def floor_material(spec: SyntheticScene) -> Material:
    """Checker tiles, wood-like bands, or plain (``spec.floor_texture``)."""
    tex = None
    if spec.floor_texture == "tiles":
        tex = CheckerTexture(spec.floor_albedo, spec.floor_albedo2, square_size=spec.floor_checker_size)
    elif spec.floor_texture == "wood":
        tex = BandsTexture(spec.floor_albedo, spec.floor_albedo2, band_size=spec.floor_checker_size)
    elif spec.floor_texture == "noise":
        tex = NoiseTexture(spec.floor_albedo, spec.floor_albedo2, scale_size=spec.floor_checker_size)
    elif spec.floor_texture == "paving":
        tex = paving(spec.floor_albedo, spec.floor_albedo2, spec.floor_checker_size)
    return lambert(spec.floor_albedo, tex)


def room_scene(spec: SyntheticScene, sky: bool = True, lamps: bool = True, camera=None,
               settings: RenderSettings | None = None, objects=()) -> Scene:
    """``spec`` as a :class:`sunlit.scene.Scene` in camera space: floor and
    boxes as scenery (room-frame meshes under the room -> camera transform,
    so textures stay in room coordinates), lamps, window portals, the sun
    and the sky. ``sky=False, lamps=False`` leaves the sun alone (the
    ``shading_sun`` render)."""
    M = spec.world_to_camera()
    s = 60.0
    floor = Mesh([(-s, -s, 0), (s, -s, 0), (s, s, 0), (-s, s, 0)], [(0, 1, 2, 3)])
    scenery = [SceneObject(mesh=floor, transform=M, material=floor_material(spec))]
    scenery += [SceneObject(mesh=box_mesh(b.center, b.size, b.yaw_deg), transform=M,
                            material=lambert(b.albedo, b.texture))
                for b in spec.boxes]
    scenery += [SceneObject(mesh=Mesh(c.corners(), [(0, 1, 2, 3)]), transform=M,
                            material=Material(base_color=c.albedo, roughness=1.0, specular=0.0, alpha=c.mask))
                for c in spec.cards]
    lights = [PointLight(position=spec.to_cam(pos), power_w=power, color=colour, radius=0.05)
              for pos, power, colour in (spec.lamps if lamps else [])]
    up = M[:3, :3] @ np.array([0.0, 0.0, 1.0])
    for centre, size, normal in spec.portals:
        horizontal = abs(normal[2]) >= 0.9          # a skylight: its size along room x, y
        lights.append(Portal(position=spec.to_cam(centre), direction=M[:3, :3] @ np.asarray(normal, float),
                             size=size, axis_x=M[:3, :3] @ np.array([1.0, 0.0, 0.0]) if horizontal else up))
    envmap = gradient = None
    if sky and spec.sky_model == "perez":
        envmap = Envmap(spec.perez_sky_envmap())
    elif sky and spec.sky_model == "image":
        envmap = Envmap(np.asarray(spec.sky_image, np.float32))
    elif sky:
        gradient = GradientSky(up=up, sky_radiance=spec.sky_color, ground_radiance=spec.ground_color)
    sun = Sun(direction=spec.sun_direction_cam(), irradiance=tuple(spec.sun_irradiance_rgb()),
              angle_deg=spec.sun_angle_deg)
    return Scene(camera=camera or spec.camera(), objects=list(objects), scenery=scenery, lights=lights,
                 sun=sun, envmap=envmap, sky=gradient,
                 settings=settings or RenderSettings(samples=spec.samples, seed=spec.seed,
                                                     transparent_film=False))


def _settings(spec, samples=None, denoise=True, max_bounces=8, passes=()) -> RenderSettings:
    return RenderSettings(samples=samples or spec.samples, seed=spec.seed, denoise=denoise,
                          max_bounces=max_bounces, transparent_film=False, passes=passes)


# ---------------------------------------------------------------------------
# Ground truth
# ---------------------------------------------------------------------------


def render_scene_folder(spec: SyntheticScene, envmap_size=(256, 128)) -> SceneFolder:
    """Photo and every ground-truth map of ``spec`` (three renders).

    The photo is denoised; the shading is ``photo / albedo`` (exact for the
    Lambertian surfaces, and clean where the Diffuse Direct/Indirect passes,
    which are not denoised, are noisy), falling back to those passes where the
    albedo is ~0. ``shading_sun`` is the Diffuse Direct pass of a render lit by
    the sun alone with no bounces; ``shading_env = shading - shading_sun``
    clipped at 0, and ``shading`` is then their sum, so both SPEC identities
    hold (``bench make`` checks them on every case).
    """
    from sunlit.render import render_scene
    # 1. the photo and its intrinsic layers
    r = render_scene(room_scene(spec, settings=_settings(spec, passes=(
        "position", "normal", "diffuse_color", "diffuse_direct", "diffuse_indirect"))))
    photo = r.combined[..., :3]
    albedo = r.extra["Diffuse Color"]
    pass_shading = r.extra["Diffuse Direct"] + r.extra["Diffuse Indirect"]
    shading = np.where(albedo > 1e-3, photo / np.maximum(albedo, 1e-3), pass_shading)
    depth = r.extra["Position"][..., 2].copy()
    normal = r.extra["Normal"].copy()
    sky = np.linalg.norm(normal, axis=2) < 0.5
    depth[sky] = 0.0
    normal[sky] = 0.0
    # 2. direct sunlight only (sky and lamps off, no bounces)
    r2 = render_scene(room_scene(spec, sky=False, lamps=False, settings=_settings(
        spec, samples=max(64, spec.samples), denoise=False, max_bounces=0, passes=("diffuse_direct",))))
    shading_sun = r2.extra["Diffuse Direct"]
    # 3. the envmap seen from the insertion point, object absent
    envmap = render_envmap(spec, envmap_size)
    keep = ~sky[..., None]
    shading_sun = np.where(keep, shading_sun, 0.0)
    # Not clipped: along sun-patch edges the denoised photo is a little softer
    # than the (sharp, noise-free) sun pass, so shading_env dips slightly below 0
    # just inside a patch; keeping it makes shading = shading_sun + shading_env
    # and I = A * S hold exactly.
    shading = np.where(keep, shading, 0.0)
    shading_env = shading - shading_sun
    albedo = np.where(keep, albedo, 0.0)
    sun_dir = spec.sun_direction_cam()
    return SceneFolder(
        path=None, image=photo.astype(np.float32), camera=spec.camera(),
        depth=depth.astype(np.float32), normal=normal.astype(np.float32),
        albedo=albedo.astype(np.float32), shading=shading.astype(np.float32),
        shading_sun=shading_sun.astype(np.float32), shading_env=shading_env.astype(np.float32),
        envmap=envmap.astype(np.float32),
        lighting={"sun_direction": sun_dir.tolist(), "sun_irradiance": spec.sun_irradiance_rgb().tolist(),
                  "sun_angle_deg": spec.sun_angle_deg})


def render_envmap(spec: SyntheticScene, size=(256, 128)) -> np.ndarray:
    """Equirect panorama (SPEC axes) from ``envmap_height`` above the insertion point."""
    from sunlit.render import render_scene
    camera = PanoramaCamera(position=spec.to_cam(probe_position_room(spec)), width=size[0], height=size[1])
    scene = room_scene(spec, camera=camera, settings=_settings(spec, samples=max(16, spec.samples // 2)))
    return render_scene(scene).combined[..., :3]


def probe_position_room(spec: SyntheticScene) -> np.ndarray:
    """Where the envmap is seen from (room frame): ``envmap_height`` above the insertion point."""
    return np.asarray(spec.insert_point, float) + np.array([0, 0, spec.envmap_height])


def blocked_by_boxes(origin, dirs, boxes) -> np.ndarray:
    """Whether each ray ``origin + t dirs`` (t > 0, room frame) enters one of the ``boxes``
    (slab test in each box's own frame)."""
    hit = np.zeros(len(dirs), bool)
    for b in boxes:
        c, s = np.asarray(b.center, float), np.asarray(b.size, float) / 2
        o, d, lo, hi = origin, dirs, c - s, c + s
        if b.yaw_deg:
            o, d, lo, hi = b.to_local(origin), b.rotate_to_local(dirs), -s, s
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
        t0, t1 = (lo - o) * inv, (hi - o) * inv
        near = np.nanmax(np.minimum(t0, t1), axis=1)
        far = np.nanmin(np.maximum(t0, t1), axis=1)
        hit |= (far >= np.maximum(near, 1e-6))
    return hit


def probe_sun_disk(spec: SyntheticScene, envmap, samples: int = 4096):
    """The envmap of ``spec`` as a light probe shot in sunlight sees it: the sun's disk drawn in
    (``bench make --probe-sun``; a Blender sun lamp is invisible to camera rays, so the render
    has none).

    The disk has the case's angular diameter ``sun_angle_deg`` (0.53) and the uniform radiance
    ``L = E / (pi sin^2 rho)`` (``rho`` its angular radius) that gives a surface facing it the
    case's sun irradiance ``E`` (``int_disk L cos dw = L pi sin^2 rho``). ``samples``
    directions spread evenly over its solid angle (a Fibonacci spiral on the cap) are traced from
    the probe's position against the scene's boxes; each pixel then shows ``L`` over the share of
    it the visible samples cover (``env + share (L - env)``), so a disk smaller than a pixel keeps
    its energy, and a window bar in front of part of it hides that part.

    Returns
    -------
    (envmap, info)
        The envmap with the disk (float32) and what was drawn: ``direction_cam``, ``angle_deg``,
        ``radiance_rgb``, ``visible_fraction``, ``irradiance_rgb`` (E times the visible fraction:
        what the disk delivers to a surface facing it at the probe), ``samples``.
    """
    from sunlit.lighting.envmap.equirect import direction_to_equirect, equirect_solid_angle
    env = np.array(envmap, np.float32, copy=True)
    H, W = env.shape[:2]
    rho = np.radians(spec.sun_angle_deg) / 2.0
    a = spec.sun_direction_room()
    t1 = np.cross(a, [0.0, 0.0, 1.0] if abs(a[2]) < 0.9 else [1.0, 0.0, 0.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(a, t1)
    k = np.arange(samples) + 0.5
    cos_t = 1.0 - k / samples * (1.0 - np.cos(rho))          # uniform in solid angle over the cap
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t ** 2))
    phi = k * np.pi * (3.0 - np.sqrt(5.0))                   # the golden angle
    d_room = (cos_t[:, None] * a + sin_t[:, None] * (np.cos(phi)[:, None] * t1 + np.sin(phi)[:, None] * t2))
    visible = ~blocked_by_boxes(probe_position_room(spec), d_room, spec.boxes)
    E = spec.sun_irradiance_rgb()
    L = E / (np.pi * np.sin(rho) ** 2)
    omega_cap = 2.0 * np.pi * (1.0 - np.cos(rho))
    if visible.any():
        u, v = direction_to_equirect(d_room[visible] @ spec.world_to_camera()[:3, :3].T, W, H)
        cols, rows = np.minimum(u.astype(int), W - 1), np.minimum(v.astype(int), H - 1)
        counts = np.zeros((H, W))
        np.add.at(counts, (rows, cols), 1.0)
        share = np.minimum(counts * (omega_cap / samples) / equirect_solid_angle(W, H), 1.0)[..., None]
        env = (env + share * (L[None, None, :] - env)).astype(np.float32)
    frac = float(visible.mean())
    return env, {"direction_cam": spec.sun_direction_cam().tolist(), "angle_deg": float(spec.sun_angle_deg),
                 "radiance_rgb": L.tolist(), "visible_fraction": frac, "irradiance_rgb": (E * frac).tolist(),
                 "samples": int(samples)}


def floor_point_at_pixel(spec: SyntheticScene, col, row):
    """Camera-space point of the floor (room z = 0) seen at pixel centre (col, row),
    and the floor normal: the proxy plane the insertion pipeline builds there."""
    p = spec.floor_point_room(col, row)
    if p is None:
        raise ValueError(f"pixel {col},{row} does not see the floor")
    return spec.to_cam(p), spec.world_to_camera()[:3, :3] @ np.array([0.0, 0.0, 1.0])


def render_insertion_ground_truth(spec: SyntheticScene, mesh_path, height, pixel, up_axis="y",
                                  rotate_deg=0.0, material=None, samples=None):
    """The fully path-traced insertion (object really in the room, standing on
    the floor seen at ``pixel``), its object mask (the object's pixels) and
    the object -> camera matrix."""
    from sunlit.render import mesh_bounds, render_scene
    lo, hi, _ = mesh_bounds(mesh_path)
    point, normal = floor_point_at_pixel(spec, *pixel)
    M = placement_matrix(lo, hi, Placement(point=point, normal=normal, height=height,
                                           up_axis=up_axis, rotate_deg=rotate_deg))
    obj = SceneObject(mesh_path=mesh_path, transform=M, material=material)
    r = render_scene(room_scene(spec, settings=_settings(spec, samples=samples), objects=[obj]))
    return r.combined[..., :3].astype(np.float32), r.alpha.astype(np.float32), M


def insertion_pixel(spec: SyntheticScene):
    """(col, row) where the insertion point is seen."""
    uv = spec.camera().project(spec.to_cam(spec.insert_point)[None])[0]
    return int(np.floor(uv[0])), int(np.floor(uv[1]))
