"""`sunlit intrinsics` end to end on photos ray-cast here: a textured floor and back wall, a block on the
floor casting a hard sun shadow, Lambertian, lit by a sun and a uniform ambient term. The reflectance
layer has most of the shadow removed (its shadowed / lit ratio is nearer the texture's than the photo's), the layers
multiply back to the photo, the SPEC scene folder of a view is complete and `sunlit insert --scene`
runs on it; bad input is one line and exit 2 with nothing written."""
import json

import numpy as np
import pytest

from sunlit.cli import main

W, H, F = 320, 240, 260.0
K = np.array([[F, 0, W / 2], [0, F, H / 2], [0, 0, 1.0]])
SUN = np.array([0.75, -0.35, 0.5]) / np.linalg.norm([0.75, -0.35, 0.5])   # world, towards the sun (31 deg up)
E, AMB = 2.0, 0.12
# rectangles: origin, u edge, v edge (floor, back wall, the block's top and two sides)
RECTS = [(np.array([-2.0, -2.0, 0.0]), np.array([4.0, 0, 0]), np.array([0, 4.0, 0])),
         (np.array([-2.0, 2.0, 0.0]), np.array([4.0, 0, 0]), np.array([0, 0, 2.5])),
         (np.array([-0.3, 0.2, 0.6]), np.array([0.6, 0, 0]), np.array([0, 0.6, 0])),
         (np.array([-0.3, 0.2, 0.0]), np.array([0.6, 0, 0]), np.array([0, 0, 0.6])),
         (np.array([0.3, 0.2, 0.0]), np.array([0, 0.6, 0]), np.array([0, 0, 0.6])),
         (np.array([-0.3, 0.2, 0.0]), np.array([0, 0.6, 0]), np.array([0, 0, 0.6])),
         (np.array([-0.3, 0.8, 0.0]), np.array([0.6, 0, 0]), np.array([0, 0, 0.6]))]




def hit(C, d, skip=None):
    """Nearest rectangle hit along rays C + lam d: (lam, index, s, q)."""
    best = np.full(d.shape[:-1], np.inf)
    which = np.full(d.shape[:-1], -1)
    S, Q = np.zeros(d.shape[:-1]), np.zeros(d.shape[:-1])
    for k, (o, a, b) in enumerate(RECTS):
        n = np.cross(a, b)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = ((o - C) @ n) / (d @ n)
            p = C + lam[..., None] * d
            s, q = (p - o) @ a / (a @ a), (p - o) @ b / (b @ b)
        ok = (lam > 1e-6) & (lam < best) & (s >= 0) & (s <= 1) & (q >= 0) & (q <= 1)
        best, which, S, Q = np.where(ok, lam, best), np.where(ok, k, which), np.where(ok, s, S), np.where(ok, q, Q)
    return best, which, S, Q


def render(M, texs):
    import cv2
    R, C = M[:3, :3], -M[:3, :3].T @ M[:3, 3]
    u, v = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    d = np.stack([(u - K[0, 2]) / F, (v - K[1, 2]) / F, np.ones_like(u)], -1) @ R
    lam, which, s, q = hit(C, d)
    P = C + np.where(np.isfinite(lam), lam, 0)[..., None] * d
    albedo = np.zeros((H, W, 3))
    for k in range(len(RECTS)):
        m = which == k
        tex = texs[0 if k == 0 else 1]
        T = tex.shape[0] - 1
        albedo[m] = cv2.remap(tex.astype(np.float32), (s * T).astype(np.float32), (q * T).astype(np.float32),
                              cv2.INTER_LINEAR)[m]
    normals = np.array([np.cross(a, b) / np.linalg.norm(np.cross(a, b)) for _, a, b in RECTS])
    n = normals[np.clip(which, 0, None)]
    n = n * -np.sign(np.sum(n * d, axis=-1, keepdims=True))                  # facing the camera
    lam_s, _, _, _ = hit(P + 1e-4 * n, np.broadcast_to(SUN, P.shape))
    lit = ~np.isfinite(lam_s)
    shading = E * np.clip(n @ SUN, 0, None)[..., None] * lit[..., None] / np.pi + AMB
    img = np.where((which >= 0)[..., None], albedo * shading, [0.4, 0.55, 0.8])
    return img.astype(np.float32), albedo, lit & (which == 0), which


def look_at(C, target=(0.0, 0.6, 0.4)):
    z = np.asarray(target) - C
    z /= np.linalg.norm(z)
    x = np.cross(z, [0, 0, 1.0])
    x /= np.linalg.norm(x)
    M = np.eye(4)
    M[:3, :3] = np.stack([x, np.cross(z, x), z])
    M[:3, 3] = -M[:3, :3] @ C
    return M


@pytest.fixture(scope="module")
def capture(tmp_path_factory, noise_texture):
    from sunlit.io.images import write_exr, write_image
    from sunlit.lighting.envmap.equirect import equirect_directions, rotate_envmap
    d = tmp_path_factory.mktemp("capture")
    (d / "photos").mkdir()
    texs = [noise_texture(0, lo=0.15, hi=0.85), noise_texture(1, lo=0.15, hi=0.85)]
    truth = {}
    for i, ang in enumerate(np.radians(np.linspace(-125, -55, 8))):
        C = np.array([4.2 * np.cos(ang), 4.2 * np.sin(ang) + 0.5, 1.6])
        M = look_at(C)
        img, albedo, floor_lit, which = render(M, texs)
        write_image(d / "photos" / f"v{i}.png", np.clip(img, 0, 1))
        truth[f"v{i}.png"] = (M, albedo, floor_lit, which, img)
    # the probe: a uniform sky of AMB radiance above the horizon, black below (world), in v0's camera space
    env_w = np.where((equirect_directions(64, 32) @ [0, 0, 1.0] > 0)[..., None], AMB, 0.0).astype(np.float32)
    R0 = truth["v0.png"][0][:3, :3]
    write_exr(d / "probe.exr", rotate_envmap(env_w, R0))
    return d, truth, R0 @ SUN


@pytest.fixture(scope="module")
def layers(capture, tmp_path_factory):
    d, truth, sun_cam = capture
    out = tmp_path_factory.mktemp("out") / "layers"
    assert main(["intrinsics", str(d / "photos"), "--envmap", str(d / "probe.exr"),
                 "--sun-dir", ",".join(f"{x:.6f}" for x in sun_cam), "--sun-irradiance", str(E),
                 "--views", "v0.png,v4.png", "--max-size", "640", "--rays", "32", "--no-progress",
                 "-o", str(out)]) == 0
    return out


def test_reflectance_has_the_shadow_removed(capture, layers):
    from sunlit.io.images import read_image
    _, truth, _ = capture
    M, albedo, floor_lit, which, img = truth["v4.png"]
    R = read_image(layers / "v4" / "reflectance.exr")
    floor = which == 0
    shadow = floor & ~floor_lit
    assert shadow.sum() > 200 and floor_lit.sum() > 2000
    photo_ratio = img[shadow].mean() / img[floor_lit].mean()
    true_ratio = albedo[shadow].mean() / albedo[floor_lit].mean()
    est_ratio = R[shadow].mean() / R[floor_lit].mean()
    assert photo_ratio < 0.5 * true_ratio                  # the photo has the shadow
    # the reflectance has most of the shadow removed: in log ratio to the truth, its error is 0.39 of the
    # photo's (photo 0.27 of the true ratio, reflectance 0.60; repeatable since COLMAP and Poisson run
    # on one thread; 0.42-0.51 over eight earlier threaded runs whose SfM models differed - the proxy's
    # block is soft at its edges and the points beside its silhouette carry the block's light)
    assert abs(np.log(est_ratio / true_ratio)) < 0.6 * abs(np.log(photo_ratio / true_ratio))
    layers_sum = sum(read_image(layers / "v4" / f"{k}.exr") for k in ("sun", "sky", "indirect"))
    assert np.allclose(R * layers_sum, read_image(layers / "v4" / "image.exr"), rtol=1e-3, atol=1e-4)


def test_outputs_are_a_spec_scene_folder(layers, tmp_path):
    from sunlit.data import bundled_mesh
    from sunlit.io.scene_folder import load_scene_folder
    rec = json.loads((layers / "record.json").read_text())
    assert rec["registered"] == [f"v{i}.png" for i in range(8)] and set(rec["views"]) == {"v0.png", "v4.png"}
    assert rec["sun_visibility"]["method"].startswith("section 6")
    for f in ("points.ply", "proxy.ply", "v0/layers.png", "v4/sun.exr", "v4/sky.exr", "v4/indirect.exr"):
        assert (layers / f).is_file(), f
    sf = load_scene_folder(layers / "v4")
    assert sf.camera is not None and (sf.depth > 0).mean() > 0.5 and sf.envmap is not None
    assert "sun_direction" in sf.lighting and "sun_irradiance" in sf.lighting
    out = tmp_path / "ins.png"
    assert main(["insert", "--scene", str(layers / "v4"), "--object", str(bundled_mesh()), "--at", "160,200",
                 "--height", "0.3", "--samples", "2", "--max-size", "96", "-o", str(out)]) == 0
    assert out.is_file()


def test_bad_input_is_one_line_and_writes_nothing(capture, tmp_path, capsys):
    from sunlit.io.images import write_exr
    d, _, sun_cam = capture
    sun = ",".join(f"{x:.6f}" for x in sun_cam)
    wide = tmp_path / "wide.exr"
    write_exr(wide, np.ones((32, 48, 3), np.float32))
    few = tmp_path / "few"
    few.mkdir()
    (few / "a.png").write_bytes((d / "photos" / "v0.png").read_bytes())
    cases = [([str(few), "--envmap", str(d / "probe.exr"), "--sun-dir", sun], "at least 3"),
             ([str(d / "photos"), "--envmap", str(wide), "--sun-dir", sun], "2:1"),
             ([str(d / "photos"), "--envmap", str(d / "probe.exr"), "--sun-dir", sun, "--views", "nope.png"],
              "did not register"),
             ([str(d / "photos"), "--envmap", str(d / "probe.exr"), "--sun-dir",
               ",".join(f"{-x:.6f}" for x in sun_cam)], "below the horizon"),
             ([str(d / "photos"), "--envmap", str(d / "probe.exr"), "--sun-dir", sun, "--sfm-threads", "0"],
              "--sfm-threads")]
    for args, msg in cases:
        out = tmp_path / "out"
        assert main(["intrinsics", *args, "--no-progress", "--rays", "8", "-o", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and msg in err[0], err
        assert not out.exists() and not list(tmp_path.glob("out.tmp-*"))


def test_a_probe_that_shows_the_sun_gives_its_direction_and_loses_it(capture, layers, tmp_path):
    """The probe shows the sun (E over one pixel of a 512 x 256 probe) and ``--sun auto``: the sun's
    direction is the probe's disk (within 1 deg of --sun-dir's: half a pixel), the disk is taken out
    of the sky term, and the reflectance is the sunless probe's with --sun-dir (the same model: SfM
    runs on one thread)."""
    from sunlit.io.images import read_image, write_exr
    from sunlit.lighting.envmap.equirect import (
        direction_to_equirect,
        equirect_directions,
        equirect_solid_angle,
        rotate_envmap,
    )
    d, truth, sun_cam = capture
    R0 = truth["v0.png"][0][:3, :3]
    env_w = np.where((equirect_directions(512, 256) @ [0, 0, 1.0] > 0)[..., None], AMB, 0.0).astype(np.float32)
    env = rotate_envmap(env_w, R0)
    u, v = (int(x) for x in direction_to_equirect(sun_cam, 512, 256))
    env[v, u] = AMB + E / equirect_solid_angle(512, 256)[v, u]
    write_exr(tmp_path / "sunny.exr", env)
    out = tmp_path / "layers"
    assert main(["intrinsics", str(d / "photos"), "--envmap", str(tmp_path / "sunny.exr"), "--sun", "auto",
                 "--sun-irradiance", str(E), "--views", "v4.png", "--max-size", "640", "--rays", "32", "--no-progress",
                 "-o", str(out)]) == 0
    rec = json.loads((out / "record.json").read_text())
    assert rec["sun_direction_source"] == "the probe's sun disk" and rec["envmap_sun"]["removed"]
    given = json.loads((layers / "record.json").read_text())["sun_direction_world"]    # --sun-dir, same model
    assert np.degrees(np.arccos(np.clip(np.dot(rec["sun_direction_world"], given), -1, 1))) < 1.0
    np.testing.assert_allclose(rec["envmap_sun"]["irradiance"], E, rtol=0.02)
    R, R_true_dir = (read_image(p / "v4" / "reflectance.exr") for p in (out, layers))
    # within 5% (the probes' sizes differ, 64 x 32 and 512 x 256, and the direction by a fraction of a
    # degree); the sun left in the sky term would add its E cos / pi to every point facing it
    assert np.median(np.abs(R - R_true_dir) / np.maximum(R_true_dir, 1e-3)) < 0.05
