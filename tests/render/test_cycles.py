"""Cycles back end against predictions made without Blender: where the
sunlight map lands (plane-induced homography), the irradiance it delivers
(calibration), the envmap's orientation in the world and in panoramas, the
shadow-catcher ratio and the object mask."""
import numpy as np
import pytest

from sunlit.geometry.camera import Camera
from sunlit.geometry.homography import apply_homography, homography_from_projections
from sunlit.geometry.plane import Plane, ray_plane_intersection
from sunlit.lighting.envmap.equirect import equirect_directions, sample_envmap
from sunlit.render.cycles.camera import setup_camera, setup_equirect_camera
from sunlit.render.cycles.passes import render_passes
from sunlit.render.cycles.scene import render_scene
from sunlit.render.cycles.session import reset_scene
from sunlit.render.cycles.settings import configure_render, gpu_devices
from sunlit.render.cycles.world import set_world_envmap
from sunlit.scene import Envmap, Material, ProxyPlane, RenderSettings, Scene, SceneObject, SunlightMap

W, H, F = 128, 96, 100.0
CAM = Camera(K=[[F, 0, W / 2], [0, F, H / 2], [0, 0, 1]], width=W, height=H)
FLOOR = Plane(point=[0.0, 1.0, 5.0], normal=[0.0, -1.0, 0.0])   # 1 m below the camera
FAST = RenderSettings(samples=8, denoise=False)


def _sun_dir(z=-0.3):
    v = np.array([0.25, -1.0, z])
    return v / np.linalg.norm(v)


def _map_on_floor(image, size=(3.0, 3.0), v=None):
    v = _sun_dir() if v is None else v
    return SunlightMap(image=image, direction=v, center=FLOOR.point + 2.0 * v,
                       axis_x=[1.0, 0.0, 0.0], size=size)


def _render_floor(slm, albedo=(1.0, 1.0, 1.0), **kw):
    scene = Scene(camera=CAM, plane=ProxyPlane(point=FLOOR.point, normal=FLOOR.normal,
                                               albedo=albedo, shadow_catcher=False),
                  sunlight_map=slm, settings=FAST, **kw)
    return render_scene(scene)


def test_sunlight_map_lands_where_the_homography_predicts():
    img = np.full((32, 32, 3), 0.2, np.float32)
    r0, c0 = 9, 20                      # a 3x3 bright block, centre pixel (c0+1, r0+1)
    img[r0:r0 + 3, c0:c0 + 3] = 2.0
    slm = _map_on_floor(img)
    res = _render_floor(slm)
    rad = res.combined[..., 0]
    excess = np.clip(rad - 0.2 * 2, 0, None) * (rad > 0.6)
    rows, cols = np.mgrid[0:H, 0:W]
    measured = np.array([(excess * (cols + 0.5)).sum(), (excess * (rows + 0.5)).sum()]) / excess.sum()
    P_cam = CAM.K @ np.hstack([np.eye(3), np.zeros((3, 1))])
    H_sun_to_cam = homography_from_projections(slm.projection_matrix(), P_cam, FLOOR)
    predicted = apply_homography(H_sun_to_cam, np.array([c0 + 1.5, r0 + 1.5]))
    assert np.linalg.norm(measured - predicted) <= 1.0, (measured, predicted)


def test_sunlight_map_irradiance_matches_its_pixel_value():
    """White Lambertian floor: radiance = T * cos(n, v) (shading units, SPEC)."""
    img = np.zeros((16, 16, 3), np.float32)
    img[:, :8] = (0.5, 0.25, 1.0)
    img[:, 8:] = (1.5, 1.5, 1.5)
    slm = _map_on_floor(img)
    res = _render_floor(slm)
    cos = float(np.dot(FLOOR.normal, slm.direction))
    # pixels whose floor point lies well inside each half of the map
    rays = CAM.pixel_rays()
    _, pts = ray_plane_intersection(np.zeros(3), rays, FLOOR)
    pix = np.nan_to_num(np.einsum("ij,hwj->hwi", slm.projection_matrix()[:, :3], pts)
                        + slm.projection_matrix()[:, 3])
    u, v = pix[..., 0], pix[..., 1]
    inside = (v > 2) & (v < 14)
    left, right = inside & (u > 1.5) & (u < 6.5), inside & (u > 9.5) & (u < 14.5)
    assert left.sum() > 50 and right.sum() > 50
    got_left = res.combined[left][:, :3].mean(axis=0)
    got_right = res.combined[right][:, :3].mean(axis=0)
    np.testing.assert_allclose(got_left, np.array([0.5, 0.25, 1.0]) * cos, rtol=0.03)
    np.testing.assert_allclose(got_right, np.array([1.5, 1.5, 1.5]) * cos, rtol=0.03)


def test_calibration_surface_facing_the_light_gets_the_map_value():
    v = _sun_dir()
    facing = Plane(point=[0.0, 0.0, 6.0], normal=v)
    if np.dot(facing.normal, facing.point) > 0:
        pytest.skip("plane faces away")
    T = np.full((8, 8, 3), 0.7, np.float32)
    slm = SunlightMap(image=T, direction=v, center=facing.point + 1.0 * v, axis_x=[1, 0, 0],
                      size=(20.0, 20.0))
    scene = Scene(camera=CAM, plane=ProxyPlane(point=facing.point, normal=facing.normal,
                                               albedo=(1, 1, 1), shadow_catcher=False),
                  sunlight_map=slm, settings=FAST)
    res = render_scene(scene)
    centre = res.combined[H // 2 - 10:H // 2 + 10, W // 2 - 10:W // 2 + 10, :3]
    np.testing.assert_allclose(centre.mean(axis=(0, 1)), 0.7, rtol=0.03)


def _smooth_envmap(w=128, h=64):
    d = equirect_directions(w, h)
    return (0.5 + 0.4 * d).astype(np.float32)        # R ~ x, G ~ y, B ~ z


def _render_world(camera_setup, size):
    import tempfile
    from pathlib import Path
    with tempfile.TemporaryDirectory() as td:
        sc = reset_scene()
        camera_setup(sc)
        configure_render(sc, RenderSettings(samples=4, denoise=False), film_transparent=False)
        set_world_envmap(sc, Envmap(_smooth_envmap()), Path(td))
        return render_passes(sc, Path(td))["Combined"][..., :3]


def test_envmap_lights_the_world_in_spec_axes():
    """The camera sees the world in direction d with the envmap's value at d."""
    got = _render_world(lambda sc: setup_camera(sc, CAM), None)
    want = sample_envmap(_smooth_envmap(), CAM.pixel_rays())
    assert np.abs(got - want).max() < 0.02


def test_equirect_camera_reproduces_the_envmap():
    got = _render_world(lambda sc: setup_equirect_camera(sc, (0, 0, 0), 64, 32), None)
    want = _smooth_envmap(64, 32)
    assert np.abs(got - want)[2:-2].max() < 0.02     # poles are degenerate


@pytest.mark.parametrize("cam", [
    CAM,
    Camera(K=[[90, 0, 30.0], [0, 90, 52.0], [0, 0, 1]], width=64, height=96),     # portrait, off-centre
    Camera(K=[[100, 0, 70.0], [0, 108, 44.0], [0, 0, 1]], width=W, height=H),     # fx != fy
], ids=["landscape", "portrait-shifted", "non-square-pixels"])
def test_object_mask_matches_the_projected_sphere(sphere_obj, cam):
    r, c = 0.5, np.array([0.3, 0.2, 4.0])
    M = np.eye(4)
    M[:3, :3] *= r
    M[:3, 3] = c
    scene = Scene(camera=cam, objects=[SceneObject(mesh_path=sphere_obj, transform=M,
                                                   material=Material())],
                  envmap=Envmap(np.full((16, 32, 3), 0.5, np.float32)), settings=FAST)
    res = render_scene(scene)
    rays = cam.pixel_rays()
    # distance from the sphere centre to each pixel ray < r  <=> ray hits the sphere
    along = rays @ c
    dist = np.sqrt(np.maximum(np.dot(c, c) - along ** 2, 0))
    want = dist < r
    got = res.alpha > 0.5
    iou = (got & want).sum() / (got | want).sum()
    assert iou > 0.97
    # and the object's depth is the sphere's front surface
    hit = want & got
    t = along[hit] - np.sqrt(r ** 2 - dist[hit] ** 2)
    z_want = t * rays[hit][:, 2]
    assert np.median(np.abs(res.object_depth_z[hit] - z_want)) < 0.03 * r


def test_shadow_catcher_ratio_and_no_double_shadow(sphere_obj):
    """Ratio = 1 with no object; in sun the object's shadow darkens the plane;
    inside a real shadow (map value 0) it leaves it nearly unchanged."""
    img = np.ones((64, 64, 3), np.float32)
    img[:, :32] = 0.0                                   # a real shadow over half the map
    slm = _map_on_floor(img, size=(4.0, 4.0), v=_sun_dir(z=0.6))  # shadow falls towards us
    env = Envmap(np.full((16, 32, 3), 0.1, np.float32))
    plane = ProxyPlane(point=FLOOR.point, normal=FLOOR.normal, albedo=(0.6, 0.6, 0.6))
    empty = render_scene(Scene(camera=CAM, plane=plane, envmap=env, sunlight_map=slm, settings=FAST))
    assert np.abs(empty.shadow_catcher - 1.0).max() < 1e-6
    from sunlit.compositing.differential import composite_shadow_catcher
    photo = np.random.default_rng(0).uniform(0, 1, (H, W, 3)).astype(np.float32)
    out = composite_shadow_catcher(photo, empty.combined, empty.shadow_catcher)
    assert np.abs(out - photo).max() < 1e-6
    # a sphere standing on the floor at the boundary of the real shadow
    r = 0.4
    M = np.eye(4)
    M[:3, :3] *= r
    v = slm.direction
    foot = FLOOR.point + np.array([0.0, 0.0, -1.0])
    P = slm.projection_matrix()
    shadow_u = lambda f: P[0, :3] @ (f + r * FLOOR.normal - v * r / np.dot(FLOOR.normal, v)) + P[0, 3]
    du_dx = shadow_u(foot + [1.0, 0, 0]) - shadow_u(foot)
    foot = foot + np.array([(32.0 - shadow_u(foot)) / du_dx, 0.0, 0.0])  # shadow straddles the edge
    M[:3, 3] = foot + r * FLOOR.normal
    scene = Scene(camera=CAM, plane=plane, envmap=env, sunlight_map=slm, settings=FAST,
                  objects=[SceneObject(mesh_path=sphere_obj, transform=M, material=Material())])
    res = render_scene(scene)
    R = res.shadow_catcher[..., 0]
    # where does the map's lit half fall on the floor? sun-map column >= 32 is lit
    rays = CAM.pixel_rays()
    _, pts = ray_plane_intersection(np.zeros(3), rays, FLOOR)
    u = np.nan_to_num(np.einsum("j,hwj->hw", P[0, :3], pts) + P[0, 3], nan=-1)
    free = res.alpha < 0.01
    # cast shadow of the sphere: floor points whose ray towards the sun hits it
    to_c = (M[:3, 3] - pts)
    along = np.einsum("hwj,j->hw", np.nan_to_num(to_c), v)
    d2 = np.einsum("hwj,hwj->hw", np.nan_to_num(to_c), np.nan_to_num(to_c)) - along ** 2
    in_cast = (along > 0) & (d2 < (0.8 * r) ** 2) & free
    lit_cast = in_cast & (u > 34)
    dark_cast = in_cast & (u < 30) & (u > 0)
    assert lit_cast.sum() > 5 and dark_cast.sum() > 5, (lit_cast.sum(), dark_cast.sum())
    assert np.median(R[lit_cast]) < 0.5          # the sun is blocked: strong shadow
    assert np.median(R[dark_cast]) > 0.75        # already in shadow: not darkened twice


def test_backdrop_is_seen_through_glass_but_not_by_the_camera(sphere_obj):
    """A red wall behind a glass sphere (as a Backdrop): refraction shows red,
    the camera itself still sees only the object (film transparent elsewhere)."""
    from sunlit.scene import Backdrop
    cam = Camera(K=[[60, 0, 32], [0, 60, 24], [0, 0, 1]], width=64, height=48)
    wall = cam.points_from_depth(np.full((48, 64), 6.0))
    red = np.zeros((48, 64, 3), np.float32)
    red[..., 0] = 2.0
    M = np.eye(4)
    M[:3, :3] *= 0.6
    M[:3, 3] = [0.0, 0.0, 3.0]
    glass = Material(base_color=(1, 1, 1), transmission=1.0, roughness=0.0)
    def render(backdrop):
        return render_scene(Scene(camera=cam, objects=[SceneObject(mesh_path=sphere_obj, transform=M,
                                                                      material=glass)],
                                     envmap=Envmap(np.full((16, 32, 3), 1.0, np.float32)),
                                     backdrop=backdrop, settings=FAST))
    with_wall = render(Backdrop(points=wall, radiance=red, valid=np.ones((48, 64), bool)))
    without = render(None)
    centre = (slice(20, 28), slice(28, 36))
    r_with = with_wall.combined[centre][..., :3].mean(axis=(0, 1))
    r_without = without.combined[centre][..., :3].mean(axis=(0, 1))
    assert r_with[0] > 3 * r_with[1]                   # red seen through the glass
    assert abs(r_without[0] - r_without[1]) < 0.1 * r_without[0]   # white envmap without it
    assert with_wall.alpha[:, :8].max() < 1e-3        # the wall itself is invisible to the camera


def test_plane_radiance_is_what_a_mirror_sees(sphere_obj):
    """ProxyPlane.radiance (the photo) is what glossy rays see on the plane:
    a mirror sphere's lower half reflects it (red), while the camera sees
    the plane's lit white albedo as before."""
    M = np.eye(4)
    M[:3, :3] *= 0.5
    M[:3, 3] = [0.0, 0.5, 5.0]                       # resting on the floor
    mirror = Material(base_color=(0.95, 0.95, 0.95), metallic=1.0, roughness=0.0)
    red = np.zeros((H, W, 3), np.float32)
    red[..., 0] = 1.0

    def render(radiance):
        plane = ProxyPlane(point=FLOOR.point, normal=FLOOR.normal, albedo=(0.8, 0.8, 0.8),
                           shadow_catcher=False, radiance=radiance)
        return render_scene(Scene(camera=CAM, objects=[SceneObject(mesh_path=sphere_obj, transform=M,
                                                                      material=mirror)],
                                     plane=plane, envmap=Envmap(np.full((16, 32, 3), 1.0, np.float32)),
                                     settings=FAST))
    photo, lit = render(red), render(None)
    u, v = CAM.project(np.array([[0.0, 0.85, 4.6]]))[0].astype(int)   # the sphere's lower front
    r_photo = photo.combined[v - 1:v + 2, u - 2:u + 3, :3].mean(axis=(0, 1))
    r_lit = lit.combined[v - 1:v + 2, u - 2:u + 3, :3].mean(axis=(0, 1))
    assert r_photo[0] > 3 * max(r_photo[1], 1e-3)        # the red photo in the reflection
    assert abs(r_lit[0] - r_lit[1]) < 0.1 * r_lit[0]     # the white lit plane without it
    floor = (slice(H - 10, H), slice(0, 20))             # the camera still sees the lit albedo
    assert np.allclose(photo.combined[floor][..., :3].mean((0, 1)), lit.combined[floor][..., :3].mean((0, 1)),
                       rtol=0.05)


def test_device_auto_falls_back_to_the_cpu_and_gpu_without_one_is_an_error():
    from sunlit.errors import ParameterError
    kind, _ = gpu_devices()
    scene = lambda device: Scene(camera=Camera(K=[[20, 0, 8], [0, 20, 6], [0, 0, 1]], width=16, height=12),
                                 envmap=Envmap(np.full((8, 16, 3), 0.5, np.float32)),
                                 settings=RenderSettings(samples=1, denoise=False, device=device))
    res = render_scene(scene("auto"))
    assert (res.device == "cpu") if kind is None else res.device.startswith(f"gpu ({kind}")
    assert render_scene(scene("cpu")).device == "cpu"
    if kind is None:
        with pytest.raises(ParameterError, match="--device gpu: Cycles finds no GPU"):
            render_scene(scene("gpu"))


def test_plane_radiance_beyond_the_sunlit_patch_only(sphere_obj):
    """With ``radiance_beyond`` a mirror sees the photo on the plane only
    outside the patch the sunlight map lights: the floor just in front of the
    sphere reflects as the lit plane (as without the photo) when the patch
    covers it, as the photo (red) when the patch lies elsewhere."""
    M = np.eye(4)
    M[:3, :3] *= 0.5
    M[:3, 3] = [0.0, 0.5, 5.0]
    mirror = Material(base_color=(0.95, 0.95, 0.95), metallic=1.0, roughness=0.0)
    red = np.zeros((H, W, 3), np.float32)
    red[..., 0] = 1.0
    v = _sun_dir()
    ones = np.ones((8, 8, 3), np.float32)
    covering = _map_on_floor(ones, size=(4.0, 4.0), v=v)
    elsewhere = SunlightMap(image=ones, direction=v, center=FLOOR.point + [6.0, 0.0, 6.0] + 2.0 * v,
                            axis_x=[1.0, 0.0, 0.0], size=(0.5, 0.5))

    def render(radiance, beyond):
        plane = ProxyPlane(point=FLOOR.point, normal=FLOOR.normal, albedo=(0.8, 0.8, 0.8),
                           shadow_catcher=False, radiance=radiance, radiance_beyond=beyond)
        return render_scene(Scene(camera=CAM, objects=[SceneObject(mesh_path=sphere_obj, transform=M,
                                                                      material=mirror)],
                                     plane=plane, envmap=Envmap(np.full((16, 32, 3), 1.0, np.float32)),
                                     sunlight_map=covering, settings=FAST))
    u, v_ = CAM.project(np.array([[0.0, 0.85, 4.6]]))[0].astype(int)
    spot = lambda r: r.combined[v_ - 1:v_ + 2, u - 2:u + 3, :3].mean(axis=(0, 1))
    inside, outside, lit = spot(render(red, covering)), spot(render(red, elsewhere)), spot(render(None, None))
    assert abs(inside[0] - inside[1]) < 0.1 * inside[0]          # not red: the lit plane
    assert np.allclose(inside, lit, rtol=0.1)
    assert outside[0] > 3 * max(outside[1], 1e-3)                 # the photo beyond the patch
