"""`sunlit bench make` / `bench run` on a tiny set: the cases satisfy SPEC's
identities, the modes hide what they should, bad cases are reported by name,
and scoring writes the tables."""
import json
import shutil
from pathlib import Path

import bpy  # noqa: F401  (a hard dependency: fail, do not skip, if it is broken)
import numpy as np
import pytest

from sunlit.bench.make import make_benchmark
from sunlit.bench.run import discover_cases, mode_view, run_benchmark, shadow_region
from sunlit.cli import main
from sunlit.io.images import read_exr, read_image


@pytest.fixture(scope="module")
def tiny_bench(tmp_path_factory):
    root = tmp_path_factory.mktemp("bench")
    argv = ["bench", "make", str(root), "--cases", "2", "--seed", "3", "--res", "64", "--samples", "4", "-q"]
    assert main(argv) == 0
    for case in sorted(root.glob("case_*")):              # no identity-check failure
        checks = json.loads((case / "case.json").read_text())["checks"]
        assert checks["I_eq_AS_ok"] and checks["shading_split_ok"]
    return root


def test_each_case_records_the_run_that_made_it(tiny_bench, capsys):
    """case.json holds the run record of the `bench make` that made the case (the summary's), its command
    line the one run, parsed back to the same options."""
    for case in sorted(tiny_bench.glob("case_*")):
        rec = json.loads((case / "case.json").read_text())
        run = rec["run"]
        assert run["called_as"] == "command line" and run["command_line"][1:4] == ["bench", "make", str(tiny_bench)]
        assert run["options"]["cases"] == 2 and run["options"]["seed"] == 3 and run["options"]["res"] == 64
        assert rec["seed"] == run["options"]["seed"] and rec["samples"] == run["options"]["samples"]
    # a second run keeps the cases made, and their records with them
    before = (tiny_bench / "case_000" / "case.json").read_bytes()
    summary = make_benchmark(tiny_bench, cases=2, seed=3, res=64, samples=4, progress=False)
    assert summary["kept"] == 2 and (tiny_bench / "case_000" / "case.json").read_bytes() == before


def test_cases_hold_spec_identities(tiny_bench):
    for case in sorted(tiny_bench.glob("case_*")):
        s = case / "scene"
        img, A = read_image(s / "image.exr"), read_exr(s / "albedo.exr")
        S, Ss, Se = read_exr(s / "shading.exr"), read_exr(s / "shading_sun.exr"), read_exr(s / "shading_env.exr")
        m = A.mean(axis=2) > 0.05
        rel = np.abs(A * S - img)[m] / np.maximum(img[m], 1e-4)
        assert rel.max() <= 0.01
        assert np.abs(S - Ss - Se).max() <= 1e-5
        lighting = json.loads((s / "lighting.json").read_text())
        assert abs(np.linalg.norm(lighting["sun_direction"]) - 1) < 1e-9
        info = json.loads((case / "gt" / "insert.json").read_text())
        assert (case / "gt" / info["object"]).resolve().is_file()
        # the insertion pixel sees the floor, and some sun falls near it (a real shadow edge case)
        col, row = info["pixel"]
        assert read_exr(s / "depth.exr")[row, col, 0] > 0
        assert Ss[max(row - 8, 0):row + 8, max(col - 8, 0):col + 8].max() > 0


def test_modes_hide_what_they_should(tiny_bench, tmp_path):
    scene = sorted(tiny_bench.glob("case_*"))[0] / "scene"
    views = {m: sorted(p.name for p in mode_view(scene, m, tmp_path / m).iterdir())
             for m in ("image", "geometry", "intrinsics", "given")}
    names = views.__getitem__
    assert names("image") == ["image.exr"]
    assert names("geometry") == ["camera.json", "depth.exr", "image.exr", "normal.exr"]
    assert "shading.exr" in names("intrinsics") and "shading_sun.exr" not in names("intrinsics")
    assert "envmap.exr" not in names("intrinsics") and "lighting.json" not in names("intrinsics")
    assert "envmap.exr" in names("given")


def test_shadow_region_is_where_the_insertion_changes_the_photo():
    photo = np.full((20, 20, 3), 0.5, np.float32)
    gt = photo.copy()
    gt[5:8, 5:8] *= 0.5                 # a shadow
    mask = np.zeros((20, 20), np.float32)
    mask[10:12, 10:12] = 1              # the object (excluded)
    gt[10:12, 10:12] = 0.9
    region = shadow_region(gt, photo, mask, dilate=0)
    assert region.sum() == 9 and region[5:8, 5:8].all()


def test_run_scores_given_mode_and_reports_bad_cases(tiny_bench, capsys):
    broken = tiny_bench / "case_broken"
    shutil.copytree(sorted(tiny_bench.glob("case_0*"))[0], broken)
    (broken / "gt" / "mask.png").unlink()
    cases, problems = discover_cases(tiny_bench)
    assert [c.name for c in cases] == ["case_000", "case_001"]
    assert len(problems) == 1 and "case_broken" in problems[0] and "gt/mask.png" in problems[0]
    summary = run_benchmark(tiny_bench, "projective", "given", samples=4, progress=False)
    shutil.rmtree(broken)
    assert summary["cases"] == 2 and summary["failed"] == []
    res = json.loads((tiny_bench / "results" / "projective-given" / "results.json").read_text())
    for row in res["cases"]:
        assert 0.0 < row["object_ssim"] <= 1.0 and row["object_mse"] >= 0.0
        assert row["sun_error_deg"] < 1e-6          # given mode: the true direction is the input
    assert (tiny_bench / "results" / "projective-given" / "contact_sheet.png").is_file()
    assert "projective | given | 2" in (tiny_bench / "results" / "summary.md").read_text()
    # image mode: the photo alone; a case whose photo is too small for vanishing
    # points is reported by name with the fix (--fov), not scored
    summary = run_benchmark(tiny_bench, "projective", "image", samples=4, progress=False)
    assert summary["cases"] + len(summary["failed"]) == 2
    for failure in summary["failed"]:
        assert failure.startswith("case_00") and "--fov" in failure, failure
    res = json.loads((tiny_bench / "results" / "projective-image" / "results.json").read_text())
    for row in res["cases"]:
        assert "focal_error_pct" in row and 0.0 < row["object_ssim"] <= 1.0


def test_run_on_a_folder_without_cases_is_an_error(tmp_path, capsys):
    assert main(["bench", "run", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("sunlit: error:") and "no benchmark cases" in err[-1]


def test_outdoor_cases_hold_spec_identities(tmp_path):
    summary = make_benchmark(tmp_path, cases=1, seed=1, kind="outdoor", res=48, samples=4, progress=False)
    assert summary["identity_check_failures"] == []
    checks = json.loads((tmp_path / "case_000" / "case.json").read_text())["checks"]
    assert checks["I_eq_AS_max_rel_err"] <= 0.01 and checks["shading_split_max_abs_err"] <= 1e-5


def test_results_json_records_the_run(tiny_bench, monkeypatch, capsys):
    """results.json's run (docs/SPEC.md "The run record"): the command line, the version, the cases'
    scene files with their SHA-256, the options after defaults, and the command line parsed again
    gives those options."""
    import hashlib

    import sunlit
    from sunlit import options as opt
    from sunlit.cli import build_parser
    from sunlit.io.run_record import options_json
    from sunlit.options.schema import values_from_args
    monkeypatch.chdir(tiny_bench)
    assert main(["bench", "run", ".", "--samples", "2", "--limit", "1", "-q"]) == 0
    capsys.readouterr()
    run = json.loads((tiny_bench / "results" / "projective-given" / "results.json").read_text())["run"]
    assert run["sunlit_version"] == sunlit.__version__ and run["command_line"][:3] == ["sunlit", "bench", "run"]
    scene = tiny_bench / "case_000" / "scene"
    rows = {r["path"]: r for r in run["inputs"]}
    assert len(rows) == len([p for p in scene.iterdir() if p.is_file()])
    for p in scene.iterdir():
        assert rows[str(Path("case_000") / "scene" / p.name)]["sha256"] == hashlib.sha256(p.read_bytes()).hexdigest()
    assert run["options"]["samples"] == 2 and run["options"]["mode"] == "given" and run["options"]["jobs"] == 1
    values = values_from_args(build_parser().parse_args(run["command_line"][1:]), opt.BENCH_RUN)
    assert json.loads(json.dumps(options_json(opt.BenchRunRequest.of(**values)))) == run["options"]
