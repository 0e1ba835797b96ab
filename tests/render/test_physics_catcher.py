"""Rigid-body drops (closed forms) and scanned rooms as shadow catchers (occlusion, a furnace test)."""
import numpy as np
import pytest

from sunlit.bench.scans import grid_box, uv_sphere
from sunlit.geometry.camera import Camera
from sunlit.render import render_scene, settle_objects
from sunlit.render.physics import MARGIN
from sunlit.scene import Envmap, Material, Mesh, PointLight, RenderSettings, Scene, SceneObject, ShadowCatcher


def test_a_cube_dropped_on_a_floor_rests_on_it():
    floor = Mesh(*grid_box((0, 0, -0.05), (4, 4, 0.1), 0.5))
    cube = Mesh(*grid_box((0, 0, 0), (0.2, 0.2, 0.2), 0.2))
    start = np.eye(4)
    start[:3, 3] = [0.3, -0.2, 0.6]
    out, stats = settle_objects(floor, [(cube, start, 1.0)])
    (s0,) = out
    assert s0.at_rest and stats["frames"] < 400
    # closed form: a cube of side 0.2 on the plane z = 0 has its centre at z = 0.1 (+ the two
    # collision margins), level, where it fell
    gap = 2 * MARGIN
    V = cube.vertices @ s0.matrix[:3, :3].T + s0.matrix[:3, 3]
    assert V[:, 2].min() == pytest.approx(gap, abs=2e-4)
    assert s0.matrix[2, 3] == pytest.approx(0.1 + gap, abs=2e-4)
    assert np.allclose(s0.matrix[:2, 3], [0.3, -0.2], atol=0.05)      # a flat landing: no roll-away


def test_a_tilted_cube_settles_flat_on_a_face():
    floor = Mesh(*grid_box((0, 0, -0.05), (4, 4, 0.1), 0.5))
    cube = Mesh(*grid_box((0, 0, 0), (0.2, 0.2, 0.2), 0.2))
    start = np.eye(4)
    c, s = np.cos(0.5), np.sin(0.5)
    start[:3, :3] = [[1, 0, 0], [0, c, -s], [0, s, c]]
    start[:3, 3] = [0, 0, 0.4]
    (s0,), _ = settle_objects(floor, [(cube, start, 1.0)])
    V = cube.vertices @ s0.matrix[:3, :3].T + s0.matrix[:3, 3]
    assert s0.at_rest
    assert np.sort(V[:, 2])[:4] == pytest.approx([2 * MARGIN] * 4, abs=5e-4)   # a face down: four corners on it


W, H, F = 64, 48, 60.0
CAM = Camera(K=[[F, 0, W / 2], [0, F, H / 2], [0, 0, 1]], width=W, height=H)


def test_a_catcher_wall_hides_what_is_behind_it_and_catches_shadows():
    sphere = Mesh(*uv_sphere((0.0, 0.0, 4.0), 0.5))
    wall = Mesh(*grid_box((-0.6, 0.0, 3.0), (1.2, 2.0, 0.02), 0.5))       # covers the left half, in front
    floor = Mesh(*grid_box((0, 0.55, 4.0), (6, 0.02, 6), 0.5))            # just under the sphere (y down)
    scene = Scene(camera=CAM, objects=[SceneObject(mesh=sphere, material=Material(), pass_index=3)],
                  catchers=[ShadowCatcher(wall), ShadowCatcher(floor)],
                  lights=[PointLight(position=np.array([0.0, -3.0, 7.0]), power_w=4000.0)],
                  envmap=Envmap(np.full((8, 16, 3), 0.05, np.float32)),
                  settings=RenderSettings(samples=8, denoise=False, passes=("object_index",)))
    r = render_scene(scene)
    idx = np.rint(r.extra["Object Index"][..., 0])
    cols = np.arange(W) + 0.5
    # the wall's right edge x = 0 at z = 2.99: columns left of the centre are hidden there
    assert not (idx[:, cols < W / 2 - 1] == 3).any()
    assert (idx[:, cols > W / 2 + 1] == 3).sum() > 50
    assert r.alpha[:, cols < W / 2 - 1].max() < 0.01          # the catcher itself is transparent
    # the light behind and above the sphere casts its shadow towards the camera (floor at z ~ 3.45)
    below = r.shadow_catcher[33:36, 30:35].mean()
    assert below < 0.5 and r.shadow_catcher[40:, 2:10].mean() > 0.9


def test_furnace_a_white_sphere_in_a_room_of_uniform_radiance():
    # closed form: a Lambertian sphere of albedo a inside a closed room whose every surface shows
    # radiance L to the rays that leave the sphere reflects a * L (no lights, no envmap)
    room_v, room_f = grid_box((0, 0, 2.0), (6, 6, 8), 1.0)
    room = ShadowCatcher(Mesh(room_v, room_f[:, ::-1]), radiance=np.full((len(room_v), 3), 0.4))
    sphere = Mesh(*uv_sphere((0.0, 0.0, 3.0), 0.6, 24, 48))
    scene = Scene(camera=CAM, objects=[SceneObject(mesh=sphere, material=Material(base_color=(0.5, 0.5, 0.5),
                                                                                  specular=0.0, roughness=1.0))],
                  catchers=[room], envmap=Envmap(np.zeros((8, 16, 3), np.float32)),
                  settings=RenderSettings(samples=64, denoise=True, max_bounces=1))
    r = render_scene(scene)
    inside = r.alpha > 0.99
    assert inside.sum() > 200
    rgb = r.combined[..., :3][inside]
    assert np.median(rgb) == pytest.approx(0.5 * 0.4, rel=0.03)
