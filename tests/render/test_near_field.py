"""The near field's geometry against closed forms (sunlit.render.cycles.near_field):
a glass slab of known IOR in front of the photo-textured backdrop shows it
shifted by the slab's lateral displacement, and a flat mirror shows the
backdrop texel the reflection law predicts. The backdrop carries a ramp in x
(red = a + b x) beside a constant (green = 1), so red / green is the ramp at
the point the ray hit, free of the Fresnel factors and of the noise."""
import numpy as np
import pytest

from sunlit.geometry.camera import Camera
from sunlit.render.cycles.scene import render_scene
from sunlit.scene import Backdrop, Envmap, Material, Mesh, RenderSettings, Scene, SceneObject

CAM = Camera(K=[[60, 0, 32], [0, 60, 24], [0, 0, 1]], width=64, height=48)
FAST = RenderSettings(samples=16, denoise=False)
BLACK = Envmap(np.zeros((16, 32, 3), np.float32))
A, B = 2.0, 0.5                       # the ramp: red = A + B x on the backdrop


def _ramp_backdrop(points):
    """A backdrop over an H x W x 3 point grid: red = A + B x, green = 1."""
    rad = np.zeros(points.shape, np.float32)
    rad[..., 0] = A + B * points[..., 0]
    rad[..., 1] = 1.0
    return Backdrop(points=points, radiance=rad, valid=np.ones(points.shape[:2], bool))


def _x_seen(result, rows, cols):
    """The backdrop's x where the rays of the pixels hit it (the ramp inverted)."""
    c = result.combined[rows, cols, :3].mean(axis=(0, 1))
    return (c[0] / c[1] - A) / B


def _box(centre, half, yaw):
    """A closed box (outward faces) turned by ``yaw`` about the y axis."""
    s = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * half
    c, sn = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, 0, sn], [0, 1, 0], [-sn, 0, c]])
    v = s @ R.T + centre
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    out = []
    for f in faces:
        p = v[list(f)]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        out.append(f if np.dot(n, p.mean(axis=0) - centre) > 0 else f[::-1])
    return Mesh(vertices=v, faces=out)


def test_glass_slab_shifts_the_backdrop_by_the_closed_form_offset():
    """A slab of thickness t and IOR n, its normal turned by theta from the
    camera's axis, displaces a ray along the axis sideways by
    d = t sin(theta) (1 - cos(theta) / sqrt(n^2 - sin^2(theta))) (Snell at both
    faces); the backdrop behind it is seen d further along x. A wrong IOR
    (1.33 instead of 1.5: d = 0.132 vs 0.168 m), no refraction (d = 0) or
    the backdrop's texture off its depth points would miss by more than 0.01 m."""
    t, n, theta = 0.6, 1.5, np.radians(40.0)
    wall = CAM.points_from_depth(np.full((48, 64), 6.0))
    slab = _box(np.array([0.0, 0.0, 3.0]), np.array([1.5, 1.0, t / 2]), theta)
    glass = Material(base_color=(1, 1, 1), transmission=1.0, roughness=0.0, ior=n)
    r = render_scene(Scene(camera=CAM, objects=[SceneObject(mesh=slab, transform=np.eye(4), material=glass)],
                           envmap=BLACK, backdrop=_ramp_backdrop(wall), settings=FAST))
    centre = (slice(22, 26), slice(30, 34))             # rays within 1.5 deg of the axis, symmetric about it
    s = np.sin(theta)
    d = t * s * (1.0 - np.cos(theta) / np.sqrt(n * n - s * s))
    x = _x_seen(r, *centre)
    # the slab's normal (sin, 0, cos) turned towards +x: inside, the ray bends towards it, to +x
    assert abs(x - d) < 0.01, (x, d)
    assert d > 0.16


def test_mirror_shows_the_backdrop_texel_the_reflection_law_predicts():
    """A flat mirror turned 30 deg about y in front of the camera reflects the
    rays along the axis into r = v - 2 (v.n) n, onto a backdrop wall at
    x = -3 (seen only in the mirror); the texel seen is the ramp at the
    wall point the reflected ray hits (closed form). Half the angle or a
    texture off its points would miss by more than 0.02 m."""
    a = np.radians(30.0)
    nrm = np.array([-np.sin(a), 0.0, -np.cos(a)])     # faces the camera, turned to -x
    centre = np.array([0.0, 0.0, 3.0])
    u = np.array([np.cos(a), 0.0, -np.sin(a)])                           # in the mirror, along x
    w = np.array([0.0, 1.0, 0.0])
    quad = np.array([centre + 1.2 * (i * u + j * w) for i, j in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    f = (0, 1, 2, 3)
    if np.dot(np.cross(quad[1] - quad[0], quad[2] - quad[0]), nrm) < 0:
        f = f[::-1]
    mirror = Mesh(vertices=quad, faces=[f])
    chrome = Material(base_color=(1, 1, 1), metallic=1.0, roughness=0.0)
    # the wall x = -3: a grid over y in [-2, 2], z in [-2, 8], its ramp along z (red = A + B z)
    zz, yy = np.meshgrid(np.linspace(-2.0, 8.0, 101), np.linspace(-2.0, 2.0, 41))
    pts = np.stack([np.full_like(zz, -3.0), yy, zz], axis=2)
    bd = _ramp_backdrop(pts)
    bd.radiance[..., 0] = A + B * pts[..., 2]
    bd.max_depth_jump = np.inf                           # not a depth map: z runs along the wall
    r = render_scene(Scene(camera=CAM, objects=[SceneObject(mesh=mirror, transform=np.eye(4), material=chrome)],
                           envmap=BLACK, backdrop=bd, settings=FAST))
    c = r.combined[22:26, 30:34, :3].mean(axis=(0, 1))
    z_seen = (c[0] / c[1] - A) / B
    v = np.array([0.0, 0.0, 1.0])
    refl = v - 2 * np.dot(v, nrm) * nrm
    hit = centre + refl * (-3.0 - centre[0]) / refl[0]
    assert abs(z_seen - hit[2]) < 0.02, (z_seen, hit)
    assert abs(hit[2] - centre[2]) > 1.0                 # the texel is far from the mirror's own depth


def _mirror_in_a_room():
    """A flat mirror facing the camera 2 m ahead, and a room box around the camera."""
    from sunlit.geometry.layout import RoomBox
    mirror = Mesh(vertices=[[-0.8, -0.6, 2.0], [0.8, -0.6, 2.0], [0.8, 0.6, 2.0], [-0.8, 0.6, 2.0]],
                  faces=[(0, 3, 2, 1)])
    chrome = Material(base_color=(1, 1, 1), metallic=1.0, roughness=0.0)
    up = np.array([0.0, -1.0, 0.0])
    room = RoomBox(axes=np.stack([up, [1.0, 0, 0], [0, 0, 1.0]], axis=1),
                   lo=np.array([-1.5, -3.0, -1.0]), hi=np.array([1.5, 3.0, 4.0]))
    return SceneObject(mesh=mirror, transform=np.eye(4), material=chrome), room


def _empty_backdrop(room, origin, **kw):
    return Backdrop(points=np.zeros((2, 2, 3)), radiance=np.zeros((2, 2, 3), np.float32),
                    valid=np.zeros((2, 2), bool), room=room, origin=origin, **kw)


def test_room_box_shows_the_envmap_from_its_origin_in_a_mirror():
    """A flat mirror facing the camera reflects the room box's back wall
    (behind the camera); the wall emits the envmap along (wall point -
    origin), so the reflection over the plain-envmap one is the closed-form
    ratio env(W - O) / env(reflected ray); the camera sees no box."""
    from sunlit.lighting.envmap.equirect import equirect_directions
    d = equirect_directions(64, 32)
    env = np.repeat((1.0 + 0.9 * d[..., :1]).astype(np.float32), 3, axis=2)   # varies with x only
    mirror, room = _mirror_in_a_room()
    origin = np.array([2.0, 0.0, 2.0])

    def render(backdrop):
        return render_scene(Scene(camera=CAM, objects=[mirror], envmap=Envmap(env), backdrop=backdrop,
                                  settings=FAST))
    boxed, plain = render(_empty_backdrop(room, origin)), render(None)
    c = (slice(22, 26), slice(30, 34))                   # rays near the axis: the wall point ~ (0, 0, -1)
    wall = np.array([0.0, 0.0, -1.0])
    dirn = (wall - origin) / np.linalg.norm(wall - origin)
    expected = (1.0 + 0.9 * dirn[0]) / (1.0 + 0.9 * 0.0)
    ratio = boxed.combined[c][..., 0].mean() / plain.combined[c][..., 0].mean()
    assert abs(ratio - expected) < 0.03, (ratio, expected)
    assert expected < 0.6                                   # a ratio the plain envmap could not give
    corner = (slice(0, 4), slice(0, 4))                    # off the mirror: the camera sees the world, not the box
    assert np.allclose(boxed.combined[corner][..., :3], plain.combined[corner][..., :3], rtol=0.02)


def test_room_box_scale_divides_out_the_envmaps_calibration():
    """A mirror facing the camera reflects the room box behind it; with
    ``room_scale`` (1 / the calibration's factors) each channel of the
    reflection is the envmap's radiance times its factor: a grey envmap of
    radiance 1 seen through scale (0.5, 1, 2) gives (0.5, 1, 2) x the mirror's
    reflectance. Ignoring the scale gives (1, 1, 1)."""
    mirror, room = _mirror_in_a_room()
    backdrop = _empty_backdrop(room, np.zeros(3), room_scale=(0.5, 1.0, 2.0))
    r = render_scene(Scene(camera=CAM, objects=[mirror], envmap=Envmap(np.ones((16, 32, 3), np.float32)),
                           backdrop=backdrop, settings=FAST))
    c = r.combined[20:28, 28:36, :3].mean(axis=(0, 1))
    assert c[0] / c[1] == pytest.approx(0.5, rel=0.02) and c[2] / c[1] == pytest.approx(2.0, rel=0.02), c
    assert c[1] == pytest.approx(1.0, rel=0.05)          # the mirror's reflectance ~1 at normal incidence
