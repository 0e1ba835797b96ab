"""An inserted box's shadow on a wall behind it (issue 32 item 4): with the depth map's wall as a
catch-only shadow catcher beside the proxy plane, the shadow-catcher ratio darkens the wall pixels a
numpy ray trace of the box puts in its shadow, and the composite is the photo wherever no shadow of
the box falls."""
import numpy as np

from sunlit.bench.synthetic import box_mesh
from sunlit.compositing.differential import composite_shadow_catcher, visible_object_mask
from sunlit.geometry.camera import Camera
from sunlit.geometry.plane import Plane, plane_depth_map, plane_receiver_mask
from sunlit.geometry.receivers import depth_receiver_mesh, shadow_reach
from sunlit.render import render_scene
from sunlit.scene import Envmap, Material, ProxyPlane, RenderSettings, Scene, SceneObject, ShadowCatcher, Sun

W, H, F = 128, 96, 170.0
CAM = Camera(K=[[F, 0, W / 2], [0, F, H / 2 - 18], [0, 0, 1]], width=W, height=H)
FLOOR = Plane(point=np.array([0.0, 1.0, 0.0]), normal=np.array([0.0, -1.0, 0.0]))   # y down: the floor below
WALL_Z = 4.0
LO, HI = np.array([-0.25, 0.5, 3.25]), np.array([0.25, 1.0, 3.75])                 # the box, 0.25 off the wall
SUN = np.array([1.2, -0.8, -1.0]) / np.linalg.norm([1.2, -0.8, -1.0])   # towards the sun: right, up, behind


def _depth():
    rays = CAM.pixel_rays()
    t_floor = np.where(rays[..., 1] > 1e-9, 1.0 / np.maximum(rays[..., 1], 1e-9), np.inf)
    t_wall = WALL_Z / rays[..., 2]
    t = np.minimum(t_floor, t_wall)
    return (t * rays[..., 2]).astype(np.float32), t_wall <= t_floor, rays * t[..., None]


def _in_box_shadow(points):
    """Whether the ray from each point towards the sun enters the box (slab test)."""
    with np.errstate(divide="ignore"):
        inv = 1.0 / SUN
    t0, t1 = (LO - points) * inv, (HI - points) * inv
    near, far = np.minimum(t0, t1).max(axis=-1), np.maximum(t0, t1).min(axis=-1)
    return far >= np.maximum(near, 1e-6)


def _box_pixels(rays_t):
    """Pixels whose camera ray meets the box before the floor or wall."""
    d = rays_t / np.linalg.norm(rays_t, axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = LO / d, HI / d
    near, far = np.minimum(t0, t1).max(axis=-1), np.maximum(t0, t1).min(axis=-1)
    return (far >= near) & (near > 0)


def test_the_box_shadow_falls_on_the_wall_where_a_ray_trace_puts_it_and_nowhere_else_changes():
    depth, on_wall, points = _depth()
    corners = np.array([[x, y, z] for x in (LO[0], HI[0]) for y in (LO[1], HI[1]) for z in (LO[2], HI[2])])
    centre, radius = shadow_reach(FLOOR, corners, SUN)
    mesh = depth_receiver_mesh(CAM, depth, FLOOR, centre, radius)
    assert mesh is not None and mesh.mask[on_wall].mean() > 0.2
    box = SceneObject(mesh=box_mesh((LO + HI) / 2, HI - LO), material=Material(base_color=(0.6, 0.6, 0.6),
                                                                           roughness=1.0, specular=0.0))
    scene = Scene(camera=CAM, objects=[box], plane=ProxyPlane(point=FLOOR.point, normal=FLOOR.normal, albedo=0.5),
                  catchers=[ShadowCatcher.from_receiver(mesh, 0.5)],
                  envmap=Envmap(np.full((16, 32, 3), 0.02, np.float32)),
                  sun=Sun(direction=SUN, irradiance=(5.0, 5.0, 5.0), angle_deg=0.5),
                  settings=RenderSettings(samples=16, seed=1))
    r = render_scene(scene)
    R = r.shadow_catcher[..., :3].mean(axis=2)
    truth = _in_box_shadow(points) & ~_box_pixels(points)
    wall = on_wall & mesh.mask & ~_box_pixels(points)
    shadow_wall = truth & wall
    assert shadow_wall.sum() > 60                        # the case: a good part of the shadow is on the wall
    seen = (R < 0.5) & wall
    iou = (seen & shadow_wall).sum() / (seen | shadow_wall).sum()
    assert iou > 0.85, iou
    assert np.median(R[shadow_wall]) < 0.1               # the sun's share of the light is gone there
    # the composite: the photo wherever the box casts no shadow and is not seen
    rng = np.random.default_rng(0)
    photo = rng.uniform(0.05, 1.0, (H, W, 3)).astype(np.float32)
    receiver = np.maximum(plane_receiver_mask(depth, plane_depth_map(CAM, FLOOR)), mesh.mask)
    visible = visible_object_mask(r.alpha, r.object_depth_z, depth)
    out = composite_shadow_catcher(photo, r.combined, r.shadow_catcher, visible=visible, receiver=receiver)
    import cv2
    near_shadow = cv2.dilate((truth | _box_pixels(points)).astype(np.uint8), np.ones((7, 7), np.uint8)) > 0
    lit = ~near_shadow & mesh.mask
    # elsewhere on the wall only the light the box bounces onto it or keeps from it (from
    # the sunlit floor) changes them: a few per cent, where a shadow would take 90 %
    assert np.median(np.abs(R[lit] - 1.0)) < 0.02 and np.abs(R[lit] - 1.0).max() < 0.15
    beyond = np.linalg.norm(points - centre, axis=-1) > radius
    exact = beyond & on_wall & (receiver == 0)     # (the wall pixels within 5 % of the floor plane are its)
    assert exact.sum() > 1000 and not mesh.mask[exact].any()
    assert np.array_equal(out[exact], photo[exact])     # the wall beyond the shadow's reach: the photo itself
    # without the wall among the receivers the wall keeps the photo's light: the shadow there is this change's
    receiver0 = plane_receiver_mask(depth, plane_depth_map(CAM, FLOOR))
    out0 = composite_shadow_catcher(photo, r.combined, r.shadow_catcher, visible=visible, receiver=receiver0)
    wall_only = shadow_wall & (receiver0 == 0)
    assert wall_only.sum() > 0.8 * shadow_wall.sum()
    assert np.median(out0[wall_only].mean(axis=1) / photo[wall_only].mean(axis=1)) > 0.9
    assert np.median(out[shadow_wall].mean(axis=1) / photo[shadow_wall].mean(axis=1)) < 0.15
