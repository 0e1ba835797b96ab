"""`sunlit lights` (light-source paper §4.1-4.2) on a ray-cast scan and on drawn panoramas."""
import json

import cv2
import numpy as np
import pytest

from sunlit.cli import main
from sunlit.geometry.directions import angular_error_deg
from sunlit.io.images import write_exr
from sunlit.io.scan import Scan, ScanFrame, write_ply_mesh


def _scan(s, folder=None):
    frames = [ScanFrame(file=(folder or __import__("pathlib").Path("/x")) / f"frames/{k:06d}.png", K=K,
                        cam_from_world=pose, depth=None) for k, (_, _, K, pose) in enumerate(s.frames)]
    return Scan(folder=folder or __import__("pathlib").Path("/x"), mesh_path=None, vertices=s.vertices,
                faces=s.faces, normals=s.normals, frames=frames)


def test_scan_exposures_sun_and_lamp(synth_scan):
    from sunlit.pipelines.lights import lights_from_scan
    s = synth_scan
    scan = _scan(s)
    for fr in scan.frames:
        fr.depth = "given"
    idx = {id(fr): k for k, fr in enumerate(scan.frames)}
    res = lights_from_scan(scan, lambda fr: s.frames[idx[id(fr)]][0] / 255.0,
                           lambda fr: s.frames[idx[id(fr)]][1])
    t = np.array([res.exposures[str(fr.file.relative_to(scan.folder))] for fr in scan.frames])
    # Eq. 1: exposures relative to frame 0 within 2% (8-bit frames)
    assert np.allclose(t, s.exposures / s.exposures[0], rtol=0.02)
    kinds = [r["type"] for r in res.lights]
    assert kinds[0] == "directional"
    # §4.2.2: the sun from the window pixels, to the disk's centre within 1 degree
    assert angular_error_deg(res.lights[0]["direction"], s.sun) < 1.0
    points = [r for r in res.lights if r["type"] == "point"]
    d = [np.linalg.norm(np.asarray(p["position"]) - s.lamp) for p in points]
    # §4.2.3: the brightest point light is the lamp, placed within its radius + 5 cm
    assert d[0] < s.lamp_radius + 0.05
    # the sunlit floor patch is bright but lit by the found sun: dropped, not reported as a lamp
    assert res.stats["sunlit_patches_dropped"] >= 1
    # clipped lights get the fitted strength, never below what their pixels showed
    fitted = [r for r in res.lights if r.get("intensity_source") == "fit"]
    assert fitted and all(r["intensity"] > r["intensity_lower_bound"] for r in fitted)
    assert res.stats["power_fit"]["vertices_used"] > 1000
    assert all(p["position"][1] < 1.2 for p in points[:1])


def test_cli_on_a_scan_folder(synth_scan, tmp_path, write_scan):
    scan = write_scan(synth_scan, tmp_path / "scan")
    out = tmp_path / "lights.json"
    assert main([
        "lights", str(scan), "-o", str(out), "--overlay", str(tmp_path / "l.png"),
        "--panorama-out", str(tmp_path / "p.exr"), "--no-progress", "--panorama-width", "512"]) == 0
    rec = json.loads(out.read_text())
    assert rec["frame"] == "world" and rec["lights"][0]["type"] == "directional"
    assert angular_error_deg(rec["sun_direction"], synth_scan.sun) < 1.0
    assert len(rec["exposure"]) == len(synth_scan.frames)
    assert cv2.imread(str(tmp_path / "l.png")).shape[:2] == (512, 1024)
    assert (tmp_path / "p.exr").exists()


def test_cli_refuses_a_frame_without_pose_and_writes_nothing(synth_scan, tmp_path, capsys, write_scan):
    scan = write_scan(synth_scan, tmp_path / "scan", drop_pose=3)
    out = tmp_path / "lights.json"
    assert main(["lights", str(scan), "-o", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "frame 3" in err[0] and "no pose" in err[0]
    assert not out.exists()


def test_cli_on_a_one_pixel_panorama(tmp_path):
    pano = np.zeros((512, 1024, 3), np.float32)
    pano[213, 597] = 26368.0                       # as the shared spot1Lux.hdr
    write_exr(tmp_path / "spot.exr", pano)
    out = tmp_path / "l.json"
    assert main(["lights", str(tmp_path / "spot.exr"), "-o", str(out)]) == 0
    rec = json.loads(out.read_text())
    (light,) = rec["lights"]
    d = np.asarray(light["direction"])
    u = (np.arctan2(d[0], d[2]) / (2 * np.pi) + 0.5) * 1024
    v = (0.5 - np.arcsin(-d[1]) / np.pi) * 512
    assert np.allclose([u, v], [597.5, 213.5], atol=1e-6)
    assert rec["sun_direction"] == light["direction"]


@pytest.mark.parametrize("shape,ext,msg", [((100, 300, 3), ".exr", "not 2:1"), ((64, 128, 3), ".png", "is LDR")])
def test_cli_refuses_bad_panoramas(tmp_path, capsys, shape, ext, msg):
    path = tmp_path / f"pano{ext}"
    if ext == ".exr":
        write_exr(path, np.ones(shape, np.float32))
    else:
        cv2.imwrite(str(path), np.full(shape, 128, np.uint8))
    out = tmp_path / "l.json"
    assert main(["lights", str(path), "-o", str(out), "--overlay", str(tmp_path / "o.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and msg in err[0]
    assert not out.exists() and not (tmp_path / "o.png").exists()


def _tiny_scan(tmp_path, pose, value):
    (tmp_path / "frames").mkdir(parents=True)
    cv2.imwrite(str(tmp_path / "frames/0.png"), np.full((24, 32, 3), value, np.uint8))
    write_ply_mesh(tmp_path / "mesh.ply", [[-1, -1, 2], [1, -1, 2], [0, 1, 2]], [[0, 2, 1]])
    K = [[30.0, 0, 16], [0, 30, 12], [0, 0, 1]]
    (tmp_path / "frames.json").write_text(json.dumps({"frames": [{"file": "frames/0.png", "K": K,
                                                                    "cam_from_world": pose}]}))
    return tmp_path


@pytest.mark.parametrize("pose,value,msg", [
    (np.diag([1.0, -1, -1, 1]).tolist(), 128, "behind the camera"),     # turned away: camera-to-world given?
    (np.eye(4).tolist(), 255, "see no well-exposed mesh vertex"),       # every frame over-exposed
])
def test_cli_refuses_scans_it_cannot_use(tmp_path, capsys, pose, value, msg):
    scan = _tiny_scan(tmp_path / "scan", pose, value)
    out = tmp_path / "lights.json"
    assert main(["lights", str(scan), "-o", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and msg in err[0]
    assert not out.exists()
