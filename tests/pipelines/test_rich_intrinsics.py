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
    of the sky term, and the reflectance is the sunless probe's with --sun-dir (the same model: the
    kept one is passed back with --colmap)."""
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
    assert main(["intrinsics", str(d / "photos"), "--colmap", str(layers / "sparse" / "0"),
                 "--envmap", str(tmp_path / "sunny.exr"), "--sun", "auto",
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


def test_the_diffuse_layers_in_sun_are_the_ambient(capture, layers):
    """§7.2 on the sunlit floor of v4: the sky + indirect layers against the render's ambient AMB (grey,
    unoccluded), the sun against E cos / pi. Measured (docs/benchmarks.md, "§7.2's sun / sky separation"):
    sky + indirect 16.3% median off (the total's chromaticity split 17.7%, Eq. 20 with the paper's F and
    B in intensity units 28.1%), the sun 57% (§6's visibility leaves blotches on the lit floor)."""
    from sunlit.io.images import read_image
    _, truth, _ = capture
    M, albedo, floor_lit, which, img = truth["v4.png"]
    diffuse = sum(read_image(layers / "v4" / f"{k}.exr") for k in ("sky", "indirect"))
    assert np.median(np.abs(diffuse[floor_lit].mean(-1) - AMB) / AMB) < 0.22


# --- the layers folder as SPEC and COLMAP users read it ---------------------------------------------

PLY_TYPES = {"char": "i1", "uchar": "u1", "short": "<i2", "ushort": "<u2", "int": "<i4", "uint": "<u4",
             "float": "<f4", "double": "<f8"}


def read_binary_ply(path):
    """PLY as its format's description defines it (header lines, then the elements' rows), read here:
    {element: (count, [property words])} and the body's bytes."""
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    lines = data[:end].decode("ascii").splitlines()
    assert lines[0] == "ply" and lines[1] == "format binary_little_endian 1.0", lines[:2]
    elements = {}
    for line in lines[2:-1]:
        w = line.split()
        if w[0] == "element":
            elements[w[1]] = (int(w[2]), [])
            last = w[1]
        elif w[0] == "property":
            elements[last][1].append(w[1:])
    return elements, data[end:]


def read_layers_plys(layers):
    """points.ply and proxy.ply of a layers folder read by the format's definition, checked against the
    record; the points' xyz."""
    rec = json.loads((layers / "record.json").read_text())
    els, body = read_binary_ply(layers / "points.ply")
    n, props = els["vertex"]
    assert [p[-1] for p in props] == ["x", "y", "z", "nx", "ny", "nz", "red", "green", "blue"]
    dtype = np.dtype([(p[-1], PLY_TYPES[p[0]]) for p in props])
    assert n == rec["points"] and len(body) == n * dtype.itemsize
    pts = np.frombuffer(body, dtype)
    xyz = np.stack([pts["x"], pts["y"], pts["z"]], -1)
    nrm = np.linalg.norm(np.stack([pts["nx"], pts["ny"], pts["nz"]], -1), axis=1)
    assert np.isfinite(xyz).all() and (np.abs(nrm - 1) < 1e-3).sum() >= rec["points_with_normals"]
    els, body = read_binary_ply(layers / "proxy.ply")
    (nv, vprops), (nf, fprops) = els["vertex"], els["face"]
    assert nv == rec["proxy"]["vertices"] and nf == rec["proxy"]["faces"]
    assert [p[0] for p in vprops] == ["float"] * 3 and fprops == [["list", "uchar", "int", "vertex_indices"]]
    V = np.frombuffer(body, "<f4", count=3 * nv).reshape(-1, 3)
    faces = np.frombuffer(body[12 * nv:], [("n", "u1"), ("i", "<i4", 3)])
    assert len(body) == 12 * nv + 13 * nf and (faces["n"] == 3).all()
    assert faces["i"].min() >= 0 and faces["i"].max() < nv and np.isfinite(V).all()
    return xyz


def test_points_and_proxy_are_binary_ply(layers):
    assert len(read_layers_plys(layers)) > 1000


def test_camera_json_has_world_to_camera_as_spec_defines_it(layers, capture):
    """SPEC: X_cam = world_to_camera @ [X_world, 1], OpenCV axes, row-major. The relative rotation of two
    views does not depend on the SfM world's frame: it is the true one; the proxy's depth map of a view is
    the z of the points that matrix puts in front of it."""
    from sunlit.io.images import read_image
    _, truth, _ = capture
    cams = {n: json.loads((layers / n / "camera.json").read_text()) for n in ("v0", "v4")}
    M = {n: np.asarray(c["world_to_camera"], np.float64) for n, c in cams.items()}
    for m in M.values():
        assert m.shape == (4, 4) and np.allclose(m[3], [0, 0, 0, 1])
        assert np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-9) and np.linalg.det(m[:3, :3]) > 0
    rel = M["v4"][:3, :3] @ M["v0"][:3, :3].T
    rel_true = truth["v4.png"][0][:3, :3] @ truth["v0.png"][0][:3, :3].T
    ang = np.degrees(np.arccos(np.clip((np.trace(rel.T @ rel_true) - 1) / 2, -1, 1)))
    assert ang < 2.0, ang                                       # 0.86; read as camera-to-world: 79
    centre = {n: -m[:3, :3].T @ m[:3, 3] for n, m in M.items()}
    true_c = {n: -truth[f"{n}.png"][0][:3, :3].T @ truth[f"{n}.png"][0][:3, 3] for n in M}
    ratio = np.linalg.norm(centre["v4"] - centre["v0"]) / np.linalg.norm(true_c["v4"] - true_c["v0"])
    assert 0.8 < ratio < 1.25, ratio                          # metric by the eye-level prior
    xyz = read_layers_plys(layers)
    Kv = np.asarray(cams["v4"]["K"])
    Xc = xyz @ M["v4"][:3, :3].T + M["v4"][:3, 3]
    front = Xc[:, 2] > 0
    uv = Xc[front] @ Kv.T
    uv = uv[:, :2] / uv[:, 2:]
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < W) & (uv[:, 1] >= 0) & (uv[:, 1] < H)
    assert inside.mean() > 0.5
    depth = read_image(layers / "v4" / "depth.exr")[..., 0]
    col, row = np.floor(uv[inside]).astype(int).T
    d, z = depth[row, col], Xc[front][inside, 2]
    ok = d > 0
    assert ok.mean() > 0.8 and np.median(np.abs(d[ok] - z[ok]) / z[ok]) < 0.03


def test_the_colmap_model_is_kept_and_reads_in_pycolmap(layers):
    pycolmap = pytest.importorskip("pycolmap")
    rec = json.loads((layers / "record.json").read_text())
    sparse = layers / "sparse" / "0"
    # what COLMAP 3.12+ writes: the three model files (older COLMAP reads these) and rigs / frames
    assert {"cameras.bin", "images.bin", "points3D.bin"} <= {p.name for p in sparse.iterdir()}
    model = pycolmap.Reconstruction(str(sparse))
    by_name = {im.name: im for im in model.images.values()}
    assert sorted(by_name) == rec["registered"] and model.num_points3D() > 20
    for n in ("v0", "v4"):
        cam = json.loads((layers / n / "camera.json").read_text())
        im = by_name[f"{n}.png"]
        assert np.allclose(im.cam_from_world().matrix(), np.asarray(cam["world_to_camera"])[:3], atol=1e-9)
        c = model.cameras[im.camera_id]
        assert (c.width, c.height) == (cam["width"], cam["height"]) == (W, H)
        f, cx, cy = c.params[:3]
        assert np.allclose(np.asarray(cam["K"]), [[f, 0, cx], [0, f, cy], [0, 0, 1]], atol=1e-9)


def test_the_kept_model_passed_back_gives_the_same_cameras(capture, layers, tmp_path, monkeypatch):
    import hashlib

    import sunlit
    from sunlit.cli import build_parser
    from sunlit.io.run_record import options_json
    from sunlit.options import INTRINSICS, IntrinsicsRequest
    from sunlit.options.schema import values_from_args
    d, _, sun_cam = capture
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "again"
    sparse = layers / "sparse" / "0"
    assert main(["intrinsics", str(d / "photos"), "--colmap", str(sparse), "--envmap", str(d / "probe.exr"),
                 "--sun-dir", ",".join(f"{x:.6f}" for x in sun_cam), "--sun-irradiance", str(E), "--views", "v0.png",
                 "--rays", "8", "--visibility", "proxy", "--no-progress", "-o", str(out)]) == 0
    a = json.loads((layers / "v0" / "camera.json").read_text())
    b = json.loads((out / "v0" / "camera.json").read_text())
    assert np.allclose(a["K"], b["K"], atol=1e-9) and (a["width"], a["height"]) == (b["width"], b["height"])
    assert np.allclose(a["world_to_camera"], b["world_to_camera"], atol=1e-7)
    run = json.loads((out / "record.json").read_text())["run"]          # the record of this run
    assert run["sunlit_version"] == sunlit.__version__ and run["called_as"] == "command line"
    rows = {r["path"]: r for r in run["inputs"]}
    for f in [*sorted((d / "photos").iterdir()), d / "probe.exr", *sorted(sparse.iterdir())]:
        assert rows[str(f)]["sha256"] == hashlib.sha256(f.read_bytes()).hexdigest(), f
    o = run["options"]
    assert o["colmap"] == str(sparse) and o["rays"] == 8 and o["max_size"] == 1600 and o["sfm_threads"] == 1
    values = values_from_args(build_parser().parse_args(run["command_line"][1:]), INTRINSICS)
    assert json.loads(json.dumps(options_json(IntrinsicsRequest.of(**values)))) == o


def test_a_colmap_model_of_other_photos_is_one_line(capture, layers, tmp_path, capsys):
    import cv2
    d, _, sun_cam = capture
    sun = ",".join(f"{x:.6f}" for x in sun_cam)
    renamed, resized = tmp_path / "renamed", tmp_path / "resized"
    renamed.mkdir()
    resized.mkdir()
    for p in sorted((d / "photos").iterdir()):
        (renamed / f"w{p.name}").write_bytes(p.read_bytes())
        (resized / p.name).write_bytes(p.read_bytes())
    cv2.imwrite(str(resized / "v3.png"), cv2.resize(cv2.imread(str(d / "photos" / "v3.png")), (160, 120)))
    for photos, msg in ((renamed, "'v0.png' is not among the photos"), (resized, "'v3.png' is 320 x 240 pixels")):
        out = tmp_path / "out"
        assert main(["intrinsics", str(photos), "--colmap", str(layers / "sparse" / "0"), "--envmap",
                     str(d / "probe.exr"), "--sun-dir", sun, "--no-progress", "-o", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("sunlit: error: --colmap") and msg in err[0], err
        assert not out.exists() and not list(tmp_path.glob("out.tmp-*"))


# --- colour: the exposure check and the gray card's checks (issue 29 item 4) ------------------------

def test_a_view_exposed_1_5x_is_found_normalised_and_decomposed_as_the_others(capture, layers, tmp_path, capsys):
    """v4 photographed 1.5x brighter (clipped as an LDR photo is): the record gives its gain (1.5 within 2%,
    the other views' within 3% of 1), a warning names it, and the view decomposed is the equally exposed
    photo again (image.exr within 1%, median, of the equally exposed run's; the same model through
    --colmap). Its reflectance is not compared with that run's: the densification's optical flow on the
    brighter photo gives other points and another proxy (the shading's median ratio was 0.94 and its
    spread 0.92-1.61 between the 10th and 90th percentiles, the same as between two reconstructions)."""
    import shutil

    from sunlit.io.images import read_image, write_image
    d, _, sun_cam = capture
    photos = tmp_path / "photos"
    shutil.copytree(d / "photos", photos)
    write_image(photos / "v4.png", np.clip(read_image(d / "photos" / "v4.png") * 1.5, 0, 1))
    out = tmp_path / "layers"
    assert main(["intrinsics", str(photos), "--colmap", str(layers / "sparse" / "0"), "--envmap", str(d / "probe.exr"),
                 "--sun-dir", ",".join(f"{x:.6f}" for x in sun_cam), "--sun-irradiance", str(E), "--views", "v4.png",
                 "--max-size", "640", "--rays", "32", "--no-progress", "-o", str(out)]) == 0
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("sunlit: warning")]
    assert len(err) == 1 and err[0].startswith("sunlit: warning: v4.png: exposed 1.50x v0.png"), err
    ex = json.loads((out / "record.json").read_text())["exposure"]
    assert ex["reference_view"] == "v0.png" and ex["normalised"] == ["v4.png"]
    assert np.allclose(ex["gains"]["v4.png"], 1.5, rtol=0.02)
    assert all(np.allclose(g, 1.0, atol=0.03) for n, g in ex["gains"].items() if n != "v4.png")
    img, img0 = read_image(out / "v4" / "image.exr"), read_image(layers / "v4" / "image.exr")
    ok = img0 * 1.5 < 0.98                                         # not clipped
    assert np.median(np.abs(img[ok] / np.maximum(img0[ok], 1e-3) - 1)) < 0.01


def test_a_gray_card_the_capture_cannot_use_is_one_line(capture, layers, tmp_path, capsys, monkeypatch):
    """Said right after the reconstruction: the proxy's geometry step (and all after it) never runs."""
    import sunlit.pipelines.rich_intrinsics as ri

    def no_geometry(*_):
        raise AssertionError("the card was checked after the geometry step")
    monkeypatch.setattr(ri, "geometry_step", no_geometry)
    d, _, sun_cam = capture
    sun = ",".join(f"{x:.6f}" for x in sun_cam)
    for card, msg in (("v9.png:10,10,20,20:40,40,50,50", "--gray-card: view 'v9.png' did not register"),
                      ("v4.png:10,10,20,20:300,230,330,250", "--gray-card: the box in shadow 300,230,330,250 is "
                                                             "outside v4.png (320 x 240 pixels)")):
        out = tmp_path / "out"
        assert main(["intrinsics", str(d / "photos"), "--colmap", str(layers / "sparse" / "0"), "--envmap",
                     str(d / "probe.exr"), "--sun-dir", sun, "--gray-card", card, "--rays", "8", "--no-progress",
                     "-o", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"sunlit: error: {msg}"), err
        assert not out.exists() and not list(tmp_path.glob("out.tmp-*"))
