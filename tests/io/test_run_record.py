"""The run record (``"run"`` in every JSON record, docs/SPEC.md "The run record"): the command line,
sunlit's version, each input's path and SHA-256, the options after defaults. Each test runs a command,
hashes its inputs here with hashlib, and parses the recorded command line back with the CLI's own
parser: the request it makes has the recorded options."""
import hashlib
import json
import os
from pathlib import Path

import numpy as np

import sunlit
from sunlit import options as opt
from sunlit.cli import build_parser, insert_request, main
from sunlit.options.schema import values_from_args

BUNNY = Path(sunlit.__file__).parent / "data" / "bunny_lowres.ply"


def sha(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def replayed(run):
    """The recorded command line parsed by the CLI's parser (from the recorded working folder)."""
    assert run["called_as"] == "command line" and run["command_line"][0] == "sunlit" and run["call"] is None
    assert run["cwd"] == os.getcwd()
    return build_parser().parse_args(run["command_line"][1:])


def check_run(run, inputs: dict):
    """The version, and each input file (path -> option) listed once with its bytes' SHA-256."""
    assert run["sunlit_version"] == sunlit.__version__
    rows = {r["path"]: r for r in run["inputs"]}
    assert len(rows) == len(run["inputs"])
    for path, option in inputs.items():
        row = rows[str(path)]
        assert row["sha256"] == sha(path) and row["bytes"] == Path(path).stat().st_size, path
        assert row["option"] == option
    return rows


def as_json(request):
    from sunlit.io.run_record import options_json
    return json.loads(json.dumps(options_json(request)))


def test_sha256_is_of_the_bytes_streamed_in_blocks(tmp_path):
    from sunlit.io.run_record import file_sha256
    data = np.random.default_rng(0).integers(0, 256, 3 * (1 << 20) + 17, dtype=np.uint8).tobytes()
    (tmp_path / "f").write_bytes(data)
    assert file_sha256(tmp_path / "f", block=1 << 16) == hashlib.sha256(data).hexdigest()
    assert file_sha256(tmp_path / "f") == hashlib.sha256(data).hexdigest()


def test_insert_json_records_the_run(floor_scene, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out.png"
    assert main(["insert", "--scene", str(floor_scene), "--object", str(BUNNY), "--at", "16,20", "--height", "0.3",
                 "--samples", "1", "-o", str(out), "-q"]) == 0
    rec = json.loads((tmp_path / "out.json").read_text())
    assert {"sun_direction", "plane_point", "method", "samples", "timings"} <= set(rec)     # the old fields kept
    run = rec["run"]
    scene_files = {floor_scene / n: "--scene" for n in ("image.png", "camera.json", "depth.exr", "normal.exr",
                                                        "shading_sun.exr", "envmap.exr", "lighting.json")}
    rows = check_run(run, {BUNNY: "--object", **scene_files})
    assert len(rows) == 1 + len(scene_files)                 # the files read, nothing else
    o = run["options"]
    assert o["render"]["samples"] == 1 and o["render"]["seed"] == 0 and o["render"]["denoise"] is True   # defaults
    assert o["placement"]["height"] == 0.3 and o["placement"]["up_axis"] == "y"
    assert o["estimation"]["unseen_fill"] == "room"
    assert as_json(insert_request(replayed(run))) == o


def test_sun_and_calibrate_records_and_the_facade_call(box_room, tmp_path, monkeypatch, capsys):
    from sunlit.io.images import write_image
    monkeypatch.chdir(tmp_path)
    photo = tmp_path / "room.png"
    write_image(photo, box_room.image)
    assert main(["sun", "room.png", "--no-refine", "--max-size", "160"]) == 0
    run = json.loads(capsys.readouterr().out)["run"]
    check_run(run, {Path("room.png"): "image"})
    assert run["options"]["refine"] is False and run["options"]["method"] == "projective"
    assert run["options"]["max_size"] == 160 and run["options"]["sky_sun"] is True      # a default
    args = replayed(run)
    assert as_json(opt.SunRequest.of(**values_from_args(args, opt.SUN))) == run["options"]

    assert main(["calibrate", "room.png"]) == 0
    run = json.loads(capsys.readouterr().out)["run"]
    check_run(run, {Path("room.png"): "image"})
    assert run["options"]["image"] == "room.png" and run["options"]["max_size"] is None
    args = replayed(run)
    assert as_json(opt.CalibrateRequest.of(**values_from_args(args, opt.CALIBRATE))) == run["options"]

    rec = sunlit.calibrate(photo)                      # from Python: the call, said so
    assert rec["run"]["called_as"] == "python" and rec["run"]["command_line"] is None
    assert rec["run"]["call"] == f"sunlit.calibrate({str(photo)!r})"
    assert rec["run"]["inputs"][0]["sha256"] == sha(photo)


def test_lights_file_records_the_run(tmp_path, monkeypatch):
    from sunlit.io.images import write_exr
    monkeypatch.chdir(tmp_path)
    pano = np.zeros((64, 128, 3), np.float32)
    pano[20, 70] = 5000.0
    write_exr(tmp_path / "spot.exr", pano)
    assert main(["lights", "spot.exr", "-o", "l.json", "--no-progress"]) == 0
    rec = json.loads((tmp_path / "l.json").read_text())
    assert rec["version"] == 1 and rec["lights"]
    run = rec["run"]
    check_run(run, {Path("spot.exr"): "source"})
    assert run["options"]["max_lights"] == 16 and run["options"]["panorama_width"] == 1024
    args = replayed(run)
    values = values_from_args(args, opt.LIGHTS)
    assert as_json(opt.LightsRequest.of(**values)) == run["options"]


def test_a_mesh_input_lists_the_files_it_names(tmp_path):
    """An OBJ's MTL and its texture, a glTF's buffer and image (not its data: URI), each with its SHA-256;
    a name that is not there is left out."""
    from sunlit.io.run_record import inputs_json
    (tmp_path / "tex").mkdir()
    (tmp_path / "tex" / "wood.png").write_bytes(b"\x89PNG fake texture")
    (tmp_path / "m.mtl").write_bytes(b"newmtl wood\nmap_Kd -s 1 1 1 tex/wood.png\n")
    (tmp_path / "a.obj").write_bytes(b"mtllib m.mtl missing.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl wood\nf 1 2 3\n")
    (tmp_path / "b.bin").write_bytes(bytes(range(36)))
    (tmp_path / "b.gltf").write_text(json.dumps({
        "asset": {"version": "2.0"}, "buffers": [{"uri": "b.bin", "byteLength": 36}],
        "images": [{"uri": "tex/wood.png"}, {"uri": "data:image/png;base64,AAAA"}]}))
    rows = inputs_json([("--object", tmp_path / "a.obj"), ("--object", tmp_path / "b.gltf")])
    got = [(Path(r["path"]).relative_to(tmp_path).as_posix(), r["sha256"]) for r in rows]
    want = ["a.obj", "m.mtl", "tex/wood.png", "b.gltf", "b.bin"]       # wood.png once, though named twice
    assert got == [(n, sha(tmp_path / n)) for n in want]
    assert all(r["option"] == "--object" for r in rows)
