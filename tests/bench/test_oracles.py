"""``bench run``'s ``--oracle-*`` diagnostics (issue 32 item 5): which true files each adds to a mode's view."""
from sunlit.bench.run import MODE_FILES, mode_view, oracle_view_files
from sunlit.options.bench import BenchRunRequest

ALL = ("image.exr", "camera.json", "depth.exr", "normal.exr", "albedo.exr", "shading.exr", "shading_sun.exr",
       "shading_env.exr", "envmap.exr", "lighting.json")


def _scene(tmp_path):
    d = tmp_path / "scene"
    d.mkdir()
    for n in ALL:
        (d / n).write_text(n)
    return d


def test_oracle_files_join_the_intrinsics_view_and_nothing_else(tmp_path):
    scene = _scene(tmp_path)
    for opts, added in (({}, set()), ({"oracle_envmap": True}, {"envmap.exr"}),
                        ({"oracle_strength": "env"}, {"shading_env.exr"}),
                        ({"oracle_strength": "sun"}, {"shading_sun.exr"}),
                        ({"oracle_envmap": True, "oracle_strength": "both"},
                         {"envmap.exr", "shading_env.exr", "shading_sun.exr"})):
        left = dict(opts, near_field="room")
        extra = oracle_view_files(left)
        assert left == {"near_field": "room"}          # the oracles are popped, other options kept
        view = mode_view(scene, "intrinsics", tmp_path / f"view{len(list(tmp_path.iterdir()))}", extra=extra)
        names = {p.name for p in view.iterdir()}
        assert names == set(MODE_FILES["intrinsics"]) - {"image.png"} | added
        assert "lighting.json" not in names            # the sun stays hidden unless --oracle-sun


def test_oracle_tags_name_the_run_folder():
    req = BenchRunRequest(dir=".", mode="intrinsics", oracle_sun=True, oracle_envmap=True, oracle_strength="env")
    assert req.tag == "oraclesun-oracleenv-strengthenv"
    assert req.options == {"oracle_sun": True, "oracle_envmap": True, "oracle_strength": "env"}
