"""Multi-view reconstruction (multi-view paper §4.2) with COLMAP on a ray-cast scene of textured planes
whose cameras are known: every view registers, the camera centres agree with the truth up to a
similarity, the points lie on the planes; normals and the proxy on those points."""
import numpy as np
import pytest

W, H, F = 320, 240, 260.0
K = np.array([[F, 0, W / 2], [0, F, H / 2], [0, 0, 1.0]])




# a floor (z = 0) and a back wall (y = 2): origin, u edge, v edge
RECTS = [(np.array([-2.0, -2.0, 0.0]), np.array([4.0, 0, 0]), np.array([0, 4.0, 0])),
         (np.array([-2.0, 2.0, 0.0]), np.array([4.0, 0, 0]), np.array([0, 0, 2.5]))]


TARGET = np.array([0.0, 0.5, 0.5])


def look_at(C, target=TARGET):
    z = target - C
    z /= np.linalg.norm(z)
    x = np.cross(z, [0, 0, 1.0])
    x /= np.linalg.norm(x)
    R = np.stack([x, np.cross(z, x), z])
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, -R @ C
    return M


def render(M, texs):
    import cv2
    R, C = M[:3, :3], -M[:3, :3].T @ M[:3, 3]
    u, v = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    d = np.stack([(u - K[0, 2]) / F, (v - K[1, 2]) / F, np.ones_like(u)], -1) @ R
    depth, out = np.full((H, W), np.inf), np.full((H, W, 3), 0.5, np.float32)
    for (o, a, b), tex in zip(RECTS, texs):
        n = np.cross(a, b)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = ((o - C) @ n) / (d @ n)
            p = C + lam[..., None] * d
            s, q = (p - o) @ a / (a @ a), (p - o) @ b / (b @ b)
        ok = (lam > 0) & (lam < depth) & (s >= 0) & (s <= 1) & (q >= 0) & (q <= 1)
        T = tex.shape[0] - 1
        samp = cv2.remap(tex.astype(np.float32), (s * T).astype(np.float32), (q * T).astype(np.float32),
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        out[ok], depth[ok] = samp[ok], lam[ok]
    return out


@pytest.fixture(scope="module")
def scene(tmp_path_factory, noise_texture):
    from sunlit.io.images import write_image
    d = tmp_path_factory.mktemp("views")
    texs = [noise_texture(i) for i in range(len(RECTS))]
    truth = {}
    for i, ang in enumerate(np.radians(np.linspace(-120, -60, 7))):
        C = np.array([4.0 * np.cos(ang), 4.0 * np.sin(ang) + 0.5, 1.6])
        M = look_at(C)
        write_image(d / f"v{i}.png", render(M, texs))
        truth[f"v{i}.png"] = M
    return d, truth


def test_structure_from_motion_recovers_the_cameras(scene):
    from sunlit.estimation.reconstruction import photo_paths, structure_from_motion
    from sunlit.io.images import read_image
    d, truth = scene
    rec = structure_from_motion(photo_paths(d), read_image, max_size=640)
    assert sorted(v.name for v in rec.views) == sorted(truth) and rec.unregistered == []
    assert len(rec.points) > 300 and rec.visibility.shape == (len(rec.points), len(truth))
    A = np.array([v.centre for v in rec.views])
    B = np.array([-truth[v.name][:3, :3].T @ truth[v.name][:3, 3] for v in rec.views])
    A0, B0 = A - A.mean(0), B - B.mean(0)
    s = np.linalg.norm(B0) / np.linalg.norm(A0)
    U, _, Vt = np.linalg.svd(B0.T @ A0)
    Rr = U @ np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    err = np.linalg.norm((s * A0 @ Rr.T) - B0, axis=1)
    assert err.max() < 0.02 * 4.0                      # cameras 4 units from the scene
    assert abs(rec.views[0].camera.K[0, 0] / F - 1) < 0.02
    # the points lie on the floor or the wall (aligned into the true frame)
    P = s * (rec.points - A.mean(0)) @ Rr.T + B.mean(0)
    off = np.minimum(np.abs(P[:, 2]), np.abs(P[:, 1] - 2.0))
    assert np.median(off) < 0.04                        # 1% of the cameras' distance (aligned by centres only)
    # normals (Hoppe) and the proxy on them
    from sunlit.geometry.pointcloud import orient_normals, pca_normals, proxy_mesh, up_from_cameras
    n, keep = pca_normals(P, k=12)
    n = orient_normals(P, n, rec.visibility, B)
    floor = keep & (np.abs(P[:, 2]) < 0.04)
    assert np.median(n[floor] @ [0, 0, 1.0]) > np.cos(np.radians(5))
    assert up_from_cameras([truth[k] for k in truth]) @ [0, 0, 1.0] > np.cos(np.radians(5))
    V, Fc = proxy_mesh(P[keep], n[keep])
    assert len(Fc) > 100 and np.median(np.minimum(np.abs(V[:, 2]), np.abs(V[:, 1] - 2.0))) < 0.05
    # the same photos again: the same model (COLMAP on one thread, its seed fixed)
    again = structure_from_motion(photo_paths(d), read_image, max_size=640)
    assert np.array_equal(again.points, rec.points)


def test_dominant_planes_are_the_floor_and_the_wall():
    from sunlit.geometry.pointcloud import dominant_planes
    rng = np.random.default_rng(3)
    floor = np.c_[rng.uniform(-2, 2, (6000, 2)), rng.normal(0, 0.005, 6000)]
    wall = np.c_[rng.uniform(-2, 2, 3000), 2 + rng.normal(0, 0.005, 3000), rng.uniform(0, 2.5, 3000)]
    clutter = rng.uniform([-2, -2, 0], [2, 2, 2.5], (500, 3))        # 5% of the points, on no plane
    planes = dominant_planes(np.r_[floor, wall, clutter])
    assert len(planes) >= 2
    (n0, d0, tol), (n1, d1, _) = planes[:2]
    s0, s1 = np.sign(n0[2]), np.sign(n1[1])
    assert s0 * n0 @ [0, 0, 1.0] > np.cos(np.radians(0.5)) and abs(d0) < 0.01
    assert s1 * n1 @ [0, 1.0, 0] > np.cos(np.radians(0.5)) and abs(s1 * d1 + 2.0) < 0.01
    assert 0.0 < tol < 0.2
    assert all(len(p) == 3 for p in planes) and dominant_planes(floor[:50]) == []


def test_too_few_registered_photos_are_named(tmp_path):
    from sunlit.errors import InputFileError
    from sunlit.estimation.reconstruction import photo_paths, structure_from_motion
    from sunlit.io.images import read_image, write_image
    rng = np.random.default_rng(0)
    for i in range(3):                       # three unrelated noise images: nothing matches
        write_image(tmp_path / f"n{i}.png", rng.random((64, 80, 3)).astype(np.float32))
    with pytest.raises(InputFileError, match="n0.png, n1.png, n2.png"):
        structure_from_motion(photo_paths(tmp_path), read_image, threads=2)
    (tmp_path / "n2.png").unlink()
    with pytest.raises(InputFileError, match="at least 3"):
        photo_paths(tmp_path)
