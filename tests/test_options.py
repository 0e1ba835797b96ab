"""The option schema (sunlit.options) is the one definition: every option of it
is a flag of its command, a keyword of the facade and (for the studio's) a
field of the studio's request, generated; the studio's command line parses
back to the same request; no flag of before the schema is lost; an option
the chosen method ignores is refused in one line."""
import argparse
import dataclasses
from pathlib import Path

import numpy as np
import pytest

import sunlit
from sunlit import options as opt
from sunlit.cli import build_parser, insert_request, main
from sunlit.errors import ParameterError
from sunlit.options.schema import Option

#: Every command's flags before the schema (a flag lost is a test failure).
FLAGS = {
    'animate': (
        '--K --adaptive-threshold --albedo --camera --camera-height --decomposition --denoise-quality '
        '--depth-model --device --fov --full-frame --height --height-refs --intrinsics-model --jobs '
        '--layout --material-strokes --max-size --metallic --min-inv-rho --no-denoise --no-sky-sun '
        '--object/--mesh --path --plane-normal --plane-photo --roughness --samples --scene --seed '
        '--shadow-scribbles --shadows --specular --specular-exponent --sun-dir --sun-lines '
        '--sun-scribbles --transmission --up --wall-lines -o/--output <image>'),
    'bench make': (
        '--cases --frames --kind --meshes --res --samples --seed <out>'),
    'bench run': (
        '--adaptive-threshold --decomposition --fresh --full-frame --jobs --limit --method --mode '
        '--near-field --no-envmap-calibration --no-sky-sun --oracle-scale --plane-photo --samples '
        '--shadow-refine --shadows --unseen-fill --user-height-refs --user-sun-lines <dir>'),
    'calibrate': (
        '--K --camera --camera-height --fov --fspy-out --height-refs --max-size --scene-out -o/--output <image>'),
    'dataset check': (
        '--limit --no-progress <dir>'),
    'dataset make': (
        '--exposure --frames-per-scan --jobs --lights --no-progress --objects --objects-per-frame --ray '
        '--room --samples --scans --seed --threads --units -o/--output'),
    'dataset show': (
        '--columns --count --width -o/--output <dir>'),
    'decompose': (
        '--K --camera --camera-height --fov --height-refs --max-size --method --scene -o/--output <image>'),
    'demo': (
        '--no-ground-truth --samples --size -o/--output'),
    'edit': (
        '--albedo --recolour --sunset --view -o/--output <layers>'),
    'insert': (
        '--K --adaptive-threshold --albedo --at --blend --camera --camera-height --composite --decomposition '
        '--denoise-quality --depth-model --device --diffusion-model --fov --full-frame --height '
        '--height-refs --intrinsics-model --layout --lights --lights-exposure --material-strokes '
        '--max-size --metallic --method --min-inv-rho --near-field --no-denoise --no-envmap-calibration '
        '--no-sky-sun --object/--mesh --plane-normal --plane-photo --rotate --roughness --samples '
        '--save-envmap --scene --seed --shadow-refine --shadow-scribbles --shadows --specular '
        '--specular-exponent --sun-dir --sun-lines --sun-scribbles --sun-side --transmission '
        '--unseen-fill --up --wall-lines -o/--output <image>'),
    'intrinsics': (
        '--colmap --envmap --max-size --no-progress --rays --reference-view --sfm-threads --sky --sun '
        '--sun-dir --sun-irradiance --views --visibility -o/--output <photos>'),
    'lights': (
        '--max-lights --no-progress --overlay --panorama-out --panorama-width --response -o/--output '
        '<source>'),
    'studio': (
        '--host --max-upload-mb --out --port --root <PHOTO|SCENE_DIR>'),
    'sun': (
        '--at --max-size --no-refine --scene --sun-side -o/--output <image>'),
}


def _parsers():
    """Command name -> its parser ('bench run': the subcommand's)."""
    out = {}

    def walk(p, name):
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                for sub, sp in a.choices.items():
                    out[f"{name} {sub}".strip()] = sp
                    walk(sp, f"{name} {sub}".strip())
    walk(build_parser(), "")
    return out


def _flags(p) -> set:
    return {"/".join(a.option_strings) or f"<{a.metavar or a.dest}>" for a in p._actions
            if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))}


#: Flags added since the list above was taken: `sunlit sun` takes a bare photo, with insert's method and
#: photo-only options.
ADDED = {"sun": "--method --no-sky-sun --camera --fov --K --camera-height --height-refs --plane-normal --depth-model "
                "--intrinsics-model --decomposition --layout --wall-lines",
         "bench make": "--probe-sun --profile --photos --views",
         "bench run": "--kind --no-render --no-probe --oracle-sun --oracle-envmap --oracle-strength --shadow-receivers",
         "insert": "--no-sun --shadow-receivers", "animate": "--no-sun",
         "intrinsics": "--gray-card --gray-card-reflectance --white-balance"}


def test_no_flag_is_lost():
    parsers = _parsers()
    for cmd, flags in FLAGS.items():
        assert set(flags.split()) <= _flags(parsers[cmd]), (cmd, set(flags.split()) - _flags(parsers[cmd]))
        extra = _flags(parsers[cmd]) - set(flags.split()) - set(ADDED.get(cmd, "").split())
        assert extra == {"-q/--quiet", "-v/--verbose"}, (cmd, extra)


TABLES = {"insert": opt.INSERT, "animate": opt.ANIMATE, "sun": opt.SUN, "calibrate": opt.CALIBRATE,
          "decompose": opt.DECOMPOSE, "intrinsics": opt.INTRINSICS, "edit": opt.EDIT, "lights": opt.LIGHTS,
          "demo": opt.DEMO, "studio": opt.STUDIO, "bench make": opt.BENCH_MAKE, "bench run": opt.BENCH_RUN,
          "dataset make": opt.DATASET_MAKE, "dataset check": opt.DATASET_CHECK, "dataset show": opt.DATASET_SHOW}


@pytest.mark.parametrize("cmd", sorted(TABLES))
def test_every_option_is_a_flag_of_its_command_with_its_default(cmd):
    p = _parsers()[cmd]
    actions = {a.dest: a for a in p._actions}
    for o in TABLES[cmd]:
        if o.cli is None:
            continue
        a = actions[o.name]
        assert (o.cli in a.option_strings) if not o.positional else a.option_strings == [], o
        if o.kind == "bool":
            assert a.default is o.default and a.const is (not o.default), o
        elif isinstance(o.choices, dict):
            assert o.choices[a.default] == o.default, o
        elif not o.positional:
            assert a.default == o.default and a.required == o.required, o


@pytest.mark.parametrize("cmd", sorted(TABLES) + ["bench", "dataset", ""])
def test_help_shows_no_none_defaults(cmd, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*cmd.split(), "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "(default: None)" not in out and "(default: False)" not in out and "(default: True)" not in out
    if cmd:
        assert "-q, --quiet" in out and "-v, --verbose" in out


# --- the facade takes every insertion option, by keyword --------------------------------------------

BASE = {"object": "m.obj", "at": (3, 4), "height": 0.5, "output": "o.png", "scene": "s"}
PARTNERS = {"sun_scribbles": {"shadow_scribbles": Path("b.png")}, "shadow_scribbles": {"sun_scribbles": Path("a.png")}}


def _candidates(o: Option):
    """Values other than the default that the option may take (the first that checks is used)."""
    if o.kind == "bool":
        return [not o.default]
    if o.choices is not None:
        return [v for v in o.values() if v != o.default]
    if o.kind == "numbers":
        return [(0.5,) * o.count]
    if o.kind == "lines":
        return [((1.0, 2.0, 3.0, 4.0),) * (o.count or 3)]
    if o.kind == "refs":
        return [((1.0, 2.0, 1.0, 1.0, 1.5),)]
    if o.kind == "path":
        return [Path("x.png"), Path("x.blend")]
    if o.kind in ("int", "float"):
        return [v for v in (2, 17, 0.5, 100) if v != o.default]
    if o.kind == "any":
        from sunlit.scene import Material
        return [Material(roughness=0.25)]
    return ["keyframe 3"]


def _set(o: Option, method: str):
    for v in _candidates(o):
        try:
            return v, opt.insert_request(method, **{**BASE, o.key: v, **PARTNERS.get(o.key, {})})
        except ParameterError:
            continue
    raise AssertionError(f"no value of {o.key} makes a request")


def _field(req, o: Option):
    if o.group == "material":
        m = req.placement.material
        return m.base_color if o.name == "albedo" else getattr(m, o.name)
    return getattr(getattr(req, o.group) if o.group else req, o.name)


@pytest.mark.parametrize("o", [o for o in opt.INSERT_KEYWORDS if o.key not in BASE], ids=lambda o: o.key)
def test_the_facade_takes_every_insertion_option(o, monkeypatch):
    method = (o.methods or ("projective",))[0]
    value, req = _set(o, method)
    got = _field(req, o)
    if o.kind in ("lines",):
        np.testing.assert_allclose(np.asarray(got).reshape(-1, 4), np.asarray(value).reshape(-1, 4))
    elif o.kind == "numbers" and o.check is not None and "direction" in o.check.__name__:
        np.testing.assert_allclose(got, np.asarray(value) / np.linalg.norm(value))
    else:
        assert got == value or tuple(np.ravel(got)) == tuple(np.ravel(value)), (got, value)
    # and sunlit.insert passes it on (the pipeline replaced by a stand-in)
    seen = []
    monkeypatch.setattr(sunlit, "run_insertion", lambda r, m: seen.append((r, m)) or {})
    sunlit.insert(**{**BASE, o.key: value, **PARTNERS.get(o.key, {})}, method=method)
    assert seen[0][1] == method and repr(seen[0][0]) == repr(req)


@pytest.mark.parametrize("o", [o for o in opt.INSERT if o.cli and not o.positional and o.key != "method"],
                         ids=lambda o: o.cli)
def test_every_insert_flag_reaches_the_request(o, tmp_path):
    """The flag text of a value, through the CLI's parser, makes the facade's request of that value."""
    method = (o.methods or ("projective",))[0]
    value, req = _set(o, method)
    argv = ["insert", "--scene", "s", "--object", "m.obj", "--at", "3,4", "--height", "0.5", "-o", "o.png",
            "--method", method]
    for k, v in {o.key: value, **PARTNERS.get(o.key, {})}.items():
        x = next(c for c in opt.INSERT if c.key == k and c.cli)
        argv += [x.cli] if x.kind == "bool" else [x.cli, x.format(v)]
    cli = insert_request(build_parser().parse_args(argv))
    assert repr(dataclasses.replace(cli, render=dataclasses.replace(cli.render, progress=False))) == repr(req)


# --- the studio: its options are fields of its request body, its argv parses back --------------------

def test_the_studios_options_are_its_request_fields():
    from sunlit.studio.app import InsertBody
    from sunlit.studio.session import STUDIO_OPTIONS, Placement, studio_name
    body, placement = set(InsertBody.model_fields), {f.name for f in dataclasses.fields(Placement)}
    for o in STUDIO_OPTIONS:
        assert o in opt.INSERT and studio_name(o) in body and studio_name(o) in placement, o
    assert {"rotate", "up", "sun_lines", "sun_dir", "wall_lines", "albedo", "samples"} <= body


@pytest.mark.parametrize("method", ["projective", "outdoor"])
@pytest.mark.parametrize("preview", [False, True])
def test_the_studios_argv_parses_back_to_its_request(tmp_path, method, preview):
    from sunlit.studio.session import Placement, Session, build_request
    s = Session(id="x", source=tmp_path / "scene", kind="scene", folder=tmp_path, width=64, height=48,
                preview_scene=tmp_path / "scene", preview_scale=1.0)
    lines = [[10.25, 4.5, 12.125, 30.0], [20.0, 30.0, 40.0, 44.0]] if method == "outdoor" else \
        [[10.25, 4.5, 12.125, 30.0]] * 3
    p = Placement(mesh=Path("m.obj"), at=(13.37, 40.21), height=0.45, rotate=-33.3333333333, up="z",
                  albedo=(0.2, 0.3, 0.123456789123), roughness=0.35, metallic=0.1, transmission=0.05,
                  sun_lines=lines, samples=12, method=method, blend=True,
                  **({"sun_scribbles": tmp_path / "a.png", "shadow_scribbles": tmp_path / "b.png"}
                     if method == "outdoor" else {}))
    req, argv = build_request(s, p, tmp_path / "out.png", preview=preview)
    assert argv[:2] == ["sunlit", "insert"]
    cli = insert_request(build_parser().parse_args(argv[1:]))
    assert repr(dataclasses.replace(cli, render=dataclasses.replace(cli.render, progress=False))) == repr(req)
    group = req.outdoor if method == "outdoor" else req.estimation
    assert len(group.sun_lines) == len(lines) and req.placement.up_axis == "z"
    assert req.placement.material.roughness == 0.35 and (req.blend is None) == preview
    # a direction instead of the lines (negative numbers are values, not flags)
    req, argv = build_request(s, dataclasses.replace(p, sun_lines=None, sun_dir=(-0.3, -1.0, 0.2)),
                              tmp_path / "out.png", preview=preview)
    assert "--sun-dir" in argv
    np.testing.assert_allclose(req.estimation.sun_dir, np.array([-0.3, -1, 0.2]) / np.linalg.norm([-0.3, -1, 0.2]),
                               atol=1e-8)


# --- one meaning of --sun-lines per method; an option the method ignores is refused ----------------

def _insert_argv(floor_scene, tmp_path, *extra):
    return ["insert", "--scene", str(floor_scene), "--object", "m.obj", "--at", "16,20", "--height", "0.3",
            "-o", str(tmp_path / "o.png"), *extra]


def test_sun_lines_mean_what_the_method_reads():
    three = "1,2,3,4;5,6,7,8;9,10,11,12"
    base = ["insert", "--scene", "s", "--object", "m.obj", "--at", "1,1", "--height", "1", "-o", "o.png"]
    req = insert_request(build_parser().parse_args([*base, "--sun-lines", three]))
    assert len(req.estimation.sun_lines) == 3 and req.outdoor.sun_lines is None
    req = insert_request(build_parser().parse_args([*base, "--method", "outdoor", "--sun-lines", "1,2,3,4;5,6,7,8"]))
    assert len(req.outdoor.sun_lines) == 2 and req.estimation.sun_lines is None
    with pytest.raises(ParameterError, match="--sun-lines .*: give two lines"):
        insert_request(build_parser().parse_args([*base, "--method", "outdoor", "--sun-lines", three]))
    req = opt.insert_request("outdoor", **BASE, sun_lines=[[1, 2, 3, 4], [5, 6, 7, 8]])
    assert len(req.outdoor.sun_lines) == 2


@pytest.mark.parametrize("flags, method, line", [
    (["--sun-scribbles", "a.png", "--shadow-scribbles", "b.png"], "projective",
     "--sun-scribbles is an option of --method outdoor; --method projective ignores it"),
    (["--shadow-refine", "global"], "outdoor",
     "--shadow-refine is an option of --method projective; --method outdoor ignores it"),
    (["--no-envmap-calibration"], "outdoor",
     "--no-envmap-calibration is an option of --method projective; --method outdoor ignores it"),
    (["--composite", "additive"], "outdoor", "--composite is an option of --method projective"),
    (["--plane-photo"], "projective", "--plane-photo is an option of --method outdoor"),
    (["--save-envmap"], "outdoor", "--save-envmap is an option of --method projective"),
])
def test_an_option_the_method_ignores_is_refused(flags, method, line, floor_scene, tmp_path, capsys):
    assert main(_insert_argv(floor_scene, tmp_path, "--method", method, *flags)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"sunlit: error: {line}"), err
    assert not (tmp_path / "o.png").exists()
    # the facade says the same
    values = {"sun_scribbles": "a.png", "shadow_scribbles": "b.png"} if "--sun-scribbles" in flags else {}
    key = {"--shadow-refine": ("shadow_refine", "global"), "--no-envmap-calibration": ("calibrate_envmap", False),
           "--composite": ("composite", "additive"), "--plane-photo": ("plane_reflects_photo", True),
           "--save-envmap": ("save_envmap", True)}.get(flags[0])
    if key:
        values = {key[0]: key[1]}
    with pytest.raises(ParameterError) as exc:
        sunlit.insert(object="m.obj", at=(16, 20), height=0.3, output=tmp_path / "o.png", scene=floor_scene,
                      method=method, **values)
    assert err[0] == f"sunlit: error: {exc.value}"


def test_the_sun_given_twice_is_refused_for_the_outdoor_method_too():
    with pytest.raises(ParameterError, match="give --sun-dir or --sun-lines, not both"):
        opt.insert_request("outdoor", **BASE, sun_dir=(0, -1, 0), sun_lines=[[1, 2, 3, 4], [5, 6, 7, 8]])
    with pytest.raises(ParameterError, match="unknown insertion option 'sampels'"):
        opt.insert_request("projective", **BASE, sampels=3)


# --- the other commands' requests check themselves, as the command line does ------------------------

@pytest.mark.parametrize("cls, kwargs, flag", [
    (opt.IntrinsicsRequest, {"photos": "p", "output": "o", "rays": 2}, "--rays"),
    (opt.IntrinsicsRequest, {"photos": "p", "output": "o", "sfm_threads": 0}, "--sfm-threads"),
    (opt.IntrinsicsRequest, {"photos": "p", "output": "o", "sun_irradiance": "1,2"}, "--sun-irradiance"),
    (opt.IntrinsicsRequest, {"photos": "p", "output": "o", "max_size": 10}, "--max-size"),
    (opt.IntrinsicsRequest, {"photos": "p", "output": "o", "gray_card": "a.jpg:0,0,9,9"}, "--gray-card"),
    (opt.IntrinsicsRequest, {"photos": "p", "output": "o", "gray_card": "a.jpg:0,0,9,9:20,20,30,30",
                             "gray_card_reflectance": 2}, "--gray-card-reflectance"),
    (opt.SunRequest, {"scene": "s", "at": (float("nan"), 1)}, "--at"),
    (opt.SunRequest, {"scene": "s", "max_size": 3}, "--max-size"),
    (opt.CalibrateRequest, {"image": "p.png", "fov_deg": -5}, "--fov"),
    (opt.CalibrateRequest, {"image": "p.png", "fov_deg": 50, "K": (30, 30, 16, 12)}, "--fov or --K"),
    (opt.DecomposeRequest, {"output": "o"}, "IMAGE"),
    (opt.LightsRequest, {"source": "s", "output": "o.json", "panorama_width": 1023}, "--panorama-width"),
    (opt.LightsRequest, {"source": "s", "output": "o.json", "max_lights": 0}, "--max-lights"),
    (opt.DemoRequest, {"size": 4}, "--size"),
    (opt.StudioRequest, {"port": 0}, "--port"),
    (opt.BenchMakeRequest, {"out": "b", "cases": 0}, "--cases"),
    (opt.BenchMakeRequest, {"out": "b", "res": 8}, "--res"),
    (opt.BenchMakeRequest, {"out": "b", "kind": "scan", "frames": 2}, "--frames"),
    (opt.BenchRunRequest, {"dir": "b", "jobs": 0}, "--jobs"),
    (opt.BenchRunRequest, {"dir": "b", "method": "outdoor", "unseen_fill": "mean"}, "--unseen-fill"),
    (opt.BenchRunRequest, {"dir": "b", "method": "lights", "full_frame": True}, "--full-frame"),
    (opt.DatasetOptions, {"frames_per_scan": 0}, "--frames-per-scan"),
    (opt.DatasetOptions, {"objects_min": 5, "objects_max": 2}, "--objects-per-frame"),
    (opt.DatasetOptions, {"lights": "sun"}, "--lights"),
    (opt.DatasetShowRequest, {"dir": "d", "output": "s.png", "count": 0}, "--count"),
])
def test_requests_check_themselves(cls, kwargs, flag):
    with pytest.raises(ParameterError, match=flag.replace("-", r"\-")):
        cls.of(**kwargs)


def test_bench_run_ablations_name_their_run():
    req = opt.BenchRunRequest.of(dir="b", shadow_refine="none", calibrate_envmap=False, adaptive_threshold=0.05)
    assert req.options == {"shadow_refine": "none", "calibrate_envmap": False, "adaptive_threshold": 0.05}
    assert req.tag == "shadownone-nocalib-adaptive0.05"
    assert opt.BenchRunRequest.of(dir="b").tag is None
    args = build_parser().parse_args(["bench", "run", "b", "--no-sky-sun", "--method", "outdoor", "--shadows",
                                      "texture", "--user-sun-lines"])
    from sunlit.options.schema import values_from_args
    req = opt.BenchRunRequest.of(**values_from_args(args, opt.BENCH_RUN))
    assert req.tag == "noskysun-sunlines-texture"
    assert req.options == {"user_sun_lines": True, "sky_sun": False, "shadows": "texture"}


def test_decompose_refuses_the_scale_it_does_not_write(capsys):
    from sunlit.cli import main
    assert main(["decompose", "photo.png", "--camera-height", "1.5", "-o", "layers"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--camera-height" in err and "does not write" in err


def test_a_flag_error_names_the_command_once(capsys):
    from sunlit.cli import main
    assert main(["-q", "-v", "insert"]) == 2
    assert capsys.readouterr().err.startswith("sunlit: error: argument -v/--verbose")
    assert main(["insert", "--at", "1"]) == 2
    assert capsys.readouterr().err.startswith("sunlit: error: insert: argument --at")


def test_the_facade_documents_method_where_it_is_an_option():
    import sunlit
    for fn in (sunlit.estimate_sun, sunlit.decompose, sunlit.run_benchmark):
        assert "    method : {" in fn.__doc__, fn.__name__
