"""The depth map around an inserted object as its shadow's receiver mesh: the vertices lie on the
surfaces the depth shows (a wall's plane, exactly), the plane's pixels are left to the plane, the mesh
breaks at an occluding edge, and the ball the shadow stays in holds the shadow's far end."""
import numpy as np
import pytest

from sunlit.geometry.camera import Camera
from sunlit.geometry.plane import Plane
from sunlit.geometry.receivers import depth_receiver_mesh, shadow_reach

W, H, F = 80, 60, 70.0
CAM = Camera(K=[[F, 0, W / 2], [0, F, H / 2], [0, 0, 1]], width=W, height=H)
FLOOR = Plane(point=np.array([0.0, 1.0, 0.0]), normal=np.array([0.0, -1.0, 0.0]))   # y down: the floor below


def _floor_wall_depth(wall_z=4.0, block=None):
    """z of the floor y = 1 and a wall z = wall_z facing the camera; ``block`` (col0, col1, row0, row1, z):
    a nearer rectangle in front (an occluder)."""
    rays = CAM.pixel_rays()
    t_floor = np.where(rays[..., 1] > 1e-9, 1.0 / np.maximum(rays[..., 1], 1e-9), np.inf)
    t_wall = wall_z / rays[..., 2]
    t = np.minimum(t_floor, t_wall)
    z = t * rays[..., 2]
    if block is not None:
        c0, c1, r0, r1, zb = block
        z[r0:r1, c0:c1] = zb
    return z, t_wall <= t_floor


def test_the_mesh_is_the_wall_off_the_floor_and_breaks_at_an_occluding_edge():
    z, on_wall = _floor_wall_depth(block=(30, 40, 10, 20, 2.0))
    m = depth_receiver_mesh(CAM, z, FLOOR, centre=np.array([0.0, 0.5, 4.0]), radius=10.0)
    # every vertex is a wall or block point (none of the floor's: the plane receives there)
    assert np.all(np.abs(m.vertices[:, 1] - 1.0) > 1e-3)
    cols, rows = m.pixels[:, 0], m.pixels[:, 1]
    assert np.all(on_wall[rows, cols] | ((cols >= 30) & (cols < 40) & (rows >= 10) & (rows < 20)))
    wall_v = m.vertices[m.vertices[:, 2] > 3.0]
    assert wall_v[:, 2] == pytest.approx(4.0, abs=1e-9)          # on the wall's plane exactly
    # no triangle spans the block's edge: the z of a triangle's three vertices agree
    tz = m.vertices[m.triangles][..., 2]
    assert np.all(tz.max(axis=1) - tz.min(axis=1) < 1e-6)
    # both surfaces meshed, and the mask is the vertices' pixels
    assert (tz[:, 0] < 3).sum() == 2 * 9 * 9 and m.mask.sum() == len(m.vertices)
    # triangles turn counter-clockwise as the camera sees them: their normals face it
    p = m.vertices[m.triangles]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert np.all(np.sum(n * p.mean(axis=1), axis=1) < 0)


def test_the_ball_holds_the_shadow_and_limits_the_mesh():
    corners = np.array([[x, y, z] for x in (-0.25, 0.25) for y in (0.5, 1.0) for z in (3.25, 3.75)])
    v = np.array([0.3, -1.0, -1.2]) / np.linalg.norm([0.3, -1.0, -1.2])
    c, r = shadow_reach(FLOOR, corners, v)
    # the top back corner's shadow on the floor: 0.5 down along -v
    far = np.array([0.25, 0.5, 3.75]) - 0.5 * np.array([0.3, -1.0, -1.2])
    assert far[1] == pytest.approx(1.0) and np.linalg.norm(far - c) <= r
    z, _ = _floor_wall_depth()
    m = depth_receiver_mesh(CAM, z, FLOOR, c, r)
    assert np.all(np.linalg.norm(m.vertices - c, axis=1) <= r + 1e-9)
    assert m.mask.sum() < (z < 4.0 + 1e-6).sum()                 # not the whole wall
    assert depth_receiver_mesh(CAM, z, FLOOR, c, r, region=(0, 0, 5, 5)) is None


def test_the_photo_confirms_the_maps_sun_in_closed_form():
    from sunlit.geometry.receivers import confirmed_sun
    v = np.array([0.0, 0.0, -1.0])
    # a 4 x 4 map of shading 2 over x, y in [0, 4): pixel = (x, y)
    P = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
    img = np.full((4, 4, 3), 2.0, np.float32)
    pts = np.array([[1.5, 1.5, 5.0], [2.5, 0.5, 5.0], [1.5, 2.5, 5.0], [9.0, 9.0, 5.0], [0.5, 0.5, 5.0]])
    c60 = np.array([0.0, np.sqrt(0.75), -0.5])        # n . v = 0.5: the map brings 2 x 0.5 = 1
    normals = np.array([c60, c60, c60, c60, [0.0, 0.0, 1.0]])
    measured = np.array([0.25, 3.0, 0.0, 0.0, 0.0])
    w = confirmed_sun(pts, normals, v, img, P, measured)
    # 0.25 of the sun confirmed; more than the map's: 1; a real shadow: 0; off the map, facing away: 1
    assert w == pytest.approx([0.25, 1.0, 0.0, 1.0, 1.0])
