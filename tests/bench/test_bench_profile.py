"""`bench make --profile dev|wide` and the validity check of every case: the
dev profile draws what it drew before the profile existed, the wide profile's
parameters fall in (and spread over) their ranges, the check rejects the
known bad case (seed 7, case 4: the insertion pixel on a box's face) and
the case drawn again passes, and the spec features the wide profile needs
(turned boxes, a rolled camera, skylight portals) hold their geometry."""
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from sunlit.bench import wide
from sunlit.bench.make import draw_case
from sunlit.bench.outdoor import random_outdoor
from sunlit.bench.rooms import random_room, segment_hits_box
from sunlit.bench.synthetic import Box, SyntheticScene, blocked_by_boxes, box_mesh, room_scene
from sunlit.bench.validity import check_case, first_hit
from sunlit.cli import main
from sunlit.scene.description import Portal

OBJECTS = {k: [Path(f"{k}.obj")] for k in ("sphere", "bunny", "suzanne", "extra")}


def _plain(x):
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_plain(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    return x


def _digest(spec, pixel):
    parts = [pixel, spec.fov_deg, spec.camera_position, spec.camera_pitch_deg, spec.camera_yaw_deg,
             spec.sun_dir_room, spec.insert_point, spec.seed, spec.floor_texture, spec.lamps, spec.portals,
             spec.sky_color, spec.sun_irradiance, [(b.center, b.size, b.albedo) for b in spec.boxes]]
    return hashlib.sha256(repr(_plain(parts)).encode()).hexdigest()[:16]


# (kind, seed, index): the spec's digest, the object's height and turn, computed with the code
# before the profile and the validity check existed (commit 4a70989)
DEV_PINS = [("indoor", 0, 0, "e07d53100b662ffe", 0.28590541644894285, 45.17810769728446),
            ("indoor", 0, 1, "09f26f631ebbe9ca", 0.43749023076768334, 8.100574863277004),
            ("indoor", 0, 17, "1b78226a71c1ca92", 0.41898120745267475, -50.80909262578385),
            ("outdoor", 0, 0, "a45893ea1378d738", 0.3004175590818491, -41.96646397261931),
            ("outdoor", 3, 2, "d0383abe14989adb", 0.25354547498033336, -29.47717467352552)]


@pytest.mark.parametrize("kind, seed, index, digest, height, rotate", DEV_PINS)
def test_dev_profile_draws_what_it_drew_before(kind, seed, index, digest, height, rotate):
    drawn = draw_case(index, seed, kind, 512, 32, OBJECTS, "dev")
    assert drawn.attempts == 1 and drawn.validity["ok"]
    assert _digest(drawn.spec, drawn.pixel) == digest
    assert drawn.height == height and drawn.rotate_deg == rotate
    spec, pixel = (random_room if kind == "indoor" else random_outdoor)(np.random.default_rng([seed, index]))
    assert _digest(spec, pixel) == digest


def test_the_known_bad_case_is_rejected_and_drawn_again():
    # bench make --seed 7 --cases 8, case 4: the insertion pixel sees a box's face
    spec, pixel = random_room(np.random.default_rng([7, 4]))
    assert _digest(spec, pixel) == "c871f88c94c0d921"          # the case as it was made before the check
    v = check_case(spec, pixel, 0.33, 0.5)
    assert not v["ok"] and v["failed"] == ["surface"]
    assert v["surface"]["hit"].startswith("box") and v["surface"]["tilt_deg"] == pytest.approx(90.0)
    n_cam = spec.world_to_camera()[:3, :3] @ np.asarray(v["surface"]["normal"])
    assert np.allclose(n_cam, [-0.17, 0.38, -0.91], atol=0.01)   # the normal the issue measured
    drawn = draw_case(4, 7, "indoor", 512, 32, OBJECTS)
    assert drawn.attempts == 2 and drawn.rejected == [["surface"]] and drawn.validity["ok"]
    assert _digest(drawn.spec, drawn.pixel) != "c871f88c94c0d921"
    again = check_case(drawn.spec, drawn.pixel, drawn.height, 0.5)
    assert again["ok"] and again["surface"]["hit"] == "floor" and again["surface"]["tilt_deg"] == 0.0
    good = check_case(*random_room(np.random.default_rng([0, 0])), 0.3, 0.5)
    assert good["ok"] and good["sun"]["lit_fraction_near"] > 0.02 and good["camera"]["inside_room"]


def test_every_dev_case_of_the_development_set_passes():
    # the development forty (seed 0) and the dev outdoor twelve are valid as they are: none redrawn
    assert all(draw_case(i, 0, "indoor", 512, 32, OBJECTS).attempts == 1 for i in range(40))
    assert all(draw_case(i, 0, "outdoor", 512, 32, OBJECTS).attempts == 1 for i in range(12))


def _open_spec(**kw):
    return SyntheticScene(width=64, height=48, camera_position=(0.0, -3.0, 1.6), camera_pitch_deg=-30.0,
                          sun_dir_room=(0.0, -0.5, 1.0), insert_point=(0.0, 0.0, 0.0), **kw)


def _pixel_of(spec, p):
    uv = spec.camera().project(spec.to_cam(p)[None])[0]
    return int(np.floor(uv[0])), int(np.floor(uv[1]))


def test_each_check_fails_on_its_own_flaw():
    P = (0.0, 0.0, 0.0)
    spec = _open_spec()
    px = _pixel_of(spec, P)
    assert check_case(spec, px, 0.3, indoor=False)["ok"]
    near = _open_spec(boxes=[Box((0.3, 0.0, 0.5), (0.2, 0.2, 1.0))])        # 0.2 m from P: inside a 0.3 m footprint
    v = check_case(near, px, 0.3, indoor=False)
    x, y, _ = v["surface"]["point"]                                           # the floor point the pixel sees
    assert abs(x) < 0.05 and abs(y) < 0.05
    expected = np.hypot(max(abs(x - 0.3) - 0.1, 0.0), max(abs(y) - 0.1, 0.0))
    assert v["failed"] == ["footprint"] and v["footprint"]["clearance"] == pytest.approx(expected)
    assert check_case(near, px, 0.3, footprint=0.5, indoor=False)["ok"]      # a 0.15 m footprint clears it
    low = _open_spec()
    low.sun_dir_room = (0.0, -1.0, 0.05)                                     # 2.9 degrees high
    assert check_case(low, px, 0.3, indoor=False)["failed"] == ["sun"]
    roof = _open_spec(boxes=[Box((0.0, -0.5, 3.0), (4.0, 4.0, 0.1))])        # the sun's way blocked over 1 m around P
    v = check_case(roof, px, 0.3, indoor=False)
    assert v["failed"] == ["sun"] and v["sun"]["lit_fraction_near"] == 0.0
    inside = _open_spec(boxes=[Box((0.0, -3.0, 1.6), (0.5, 0.5, 0.5))])
    assert check_case(inside, px, 0.3, indoor=False)["failed"] == ["surface", "camera"]


def test_first_hit_on_a_turned_box():
    spec = SyntheticScene(boxes=[Box((0.0, 0.0, 0.0), (2.0, 2.0, 2.0), yaw_deg=45.0)])
    t, n, what = first_hit(spec, (0.0, -5.0, 0.5), (0.0, 1.0, 0.0))
    assert what == "box 0" and t == pytest.approx(5.0 - np.sqrt(2.0))          # its corner faces the ray
    assert abs(n[1]) == pytest.approx(np.sqrt(0.5)) and n[1] < 0 and n[2] == 0
    t, n, what = first_hit(spec, (0.3, -5.0, 3.0), (0.0, 0.0, -1.0))
    assert what == "floor" and t == pytest.approx(3.0) and np.allclose(n, [0, 0, 1])
    assert first_hit(spec, (0.0, 0.0, 0.5), (1.0, 0.0, 0.0))[2] == "inside box 0"


def test_turned_boxes_and_a_rolled_camera():
    a = box_mesh((1.0, 2.0, 0.5), (2.0, 1.0, 1.0), yaw_deg=90.0)
    b = box_mesh((1.0, 2.0, 0.5), (1.0, 2.0, 1.0))
    assert sorted(map(tuple, np.round(a.vertices, 9))) == sorted(map(tuple, np.round(b.vertices, 9)))
    box = Box((0.0, 0.0, 0.5), (2.0, 0.2, 1.0), yaw_deg=90.0)                # now 0.2 along x, 2 along y
    assert segment_hits_box(np.array([-1.0, 0.8, 0.5]), np.array([1.0, 0.8, 0.5]), box)
    assert not segment_hits_box(np.array([0.5, -1.0, 0.5]), np.array([0.5, 1.0, 0.5]), box)
    hit = blocked_by_boxes(np.array([[0.0, 0.9, 2.0], [0.5, 0.0, 2.0]]), np.array([[0, 0, -1.0]] * 2), [box])
    assert hit.tolist() == [True, False]
    flat, rolled = SyntheticScene(), SyntheticScene(camera_roll_deg=10.0)
    assert np.array_equal(flat.world_to_camera(), SyntheticScene(camera_roll_deg=0.0).world_to_camera())
    u0, u1 = flat.up_cam(), rolled.up_cam()
    ang = np.degrees(np.arctan2(u1[0], -u1[1]) - np.arctan2(u0[0], -u0[1]))
    assert ang == pytest.approx(-10.0)                          # up leans 10 deg to the left (counter-clockwise)
    assert u1[2] == pytest.approx(u0[2])                                       # the pitch is kept
    # a rolled camera: the horizon rises to the right (the documented sign)
    far_left, far_right = rolled.to_cam((-50, 1000, 1.6)), rolled.to_cam((50, 1000, 1.6))
    assert far_right[1] / far_right[2] < far_left[1] / far_left[2]


def test_a_skylight_portal_keeps_its_sides_along_the_room():
    spec = SyntheticScene(portals=[((0.0, 2.0, 3.1), (1.0, 2.0), (0.0, 0.0, -1.0))])
    portal = [lt for lt in room_scene(spec).lights if isinstance(lt, Portal)][0]
    M = spec.world_to_camera()[:3, :3]
    assert np.allclose(portal.axis_x, M @ [1.0, 0.0, 0.0]) and np.allclose(portal.direction, M @ [0, 0, -1.0])


def test_wide_rooms_fall_in_and_spread_over_their_ranges():
    specs = [wide.random_room_wide(np.random.default_rng([5150, i]), 256, 192)[0] for i in range(250)]
    draws = [s.draw for s in specs]
    rooms = np.array([d["room"] for d in draws])
    assert rooms[:, :2].min() >= 2.0 and rooms[:, :2].max() <= 12.0
    assert rooms[:, :2].min() < 3.0 and rooms[:, :2].max() > 11.0
    assert rooms[:, 2].min() >= 2.4 and rooms[:, 2].max() <= 3.8
    wins = [o for d in draws for o in d["openings"] if o["wall"] != "ceiling"]
    hts = np.array([o["z"][1] - o["z"][0] for o in wins])
    sills = np.array([o["z"][0] for o in wins])
    widths = np.array([o["u"][1] - o["u"][0] for o in wins])
    assert hts.min() >= 0.5 - 1e-9 and hts.max() <= 2.4 and hts.min() < 0.7 and hts.max() > 2.1
    assert sills.min() >= 0.0 and sills.max() <= 1.2 and sills.min() < 0.1 and sills.max() > 1.1
    assert widths.min() >= 0.4 and widths.max() <= 3.0
    assert all(o["z"][1] <= r[2] - 0.15 + 1e-9 for d, r in zip(draws, rooms) for o in d["openings"]
               if o["wall"] != "ceiling")
    n_open = np.array([len(d["openings"]) for d in draws])
    assert n_open.min() >= 1 and np.mean(n_open >= 2) > 0.3
    assert 0.2 < np.mean([any(o["wall"] == "ceiling" for o in d["openings"]) for d in draws]) < 0.5
    assert {o["wall"] for o in wins} == {"left", "right", "back", "front"}
    assert {d["walls"] for d in draws} == {"plain", "painted", "textured"}
    assert {d["floor"] for d in draws} == {"tiles", "wood", "carpet", "plain"}
    extra = np.array([d["furniture_and_clutter_boxes"] for d in draws])
    plain = np.array([d["walls"] == "plain" for d in draws])
    assert extra[plain].max() <= 6 and extra[~plain].max() > 10          # a bare room: one piece at most
    fov = np.array([s.fov_deg for s in specs])
    roll = np.array([s.camera_roll_deg for s in specs])
    pitch = np.array([s.camera_pitch_deg for s in specs])
    assert fov.min() >= 35 and fov.max() <= 100 and fov.min() < 45 and fov.max() > 90
    assert np.abs(roll).max() <= 12 and np.abs(roll).max() > 10
    assert pitch.min() >= -60 and pitch.max() <= -5
    yaws = np.array([b.yaw_deg for s in specs for b in s.boxes])
    assert np.mean((yaws % 90) > 5) > 0.02                                    # furniture off the room's axes
    elev = np.degrees(np.arcsin([s.sun_direction_room()[2] for s in specs]))
    assert elev.min() >= 8 and elev.max() <= 80 and elev.max() > 65 and elev.min() < 18
    for s, d in zip(specs, draws):                  # every box inside the room's shell (walls and ceiling)
        W, D, H = d["room"]
        c = np.array([b.center for b in s.boxes])
        assert np.all(np.abs(c[:, 0]) <= W / 2 + 0.1) and np.all(c[:, 1] >= -0.1) and np.all(c[:, 1] <= D + 0.1)
        assert np.all(c[:, 2] <= H + 0.1) and np.all(c[:, 2] > 0)


def test_wide_outdoor_scenes_fall_in_their_ranges():
    drawn = [wide.random_outdoor_wide(np.random.default_rng([5150, i]), 256, 192)[0] for i in range(120)]
    draws = [s.draw for s in drawn]
    assert {d["scene"] for d in draws} == {"street", "courtyard", "open"}
    assert {"facade", "tree", "poles", "fence"} <= {d["shadow_from"] for d in draws}
    assert {d["ground"] for d in draws} == {"paving", "asphalt", "grass", "gravel", "brick paving"}
    assert all(d["facades"] == 0 for d in draws if d["scene"] == "open")
    assert all(d["facades"] == 2 for d in draws if d["scene"] == "street")
    clouds = np.array([s.wild["clouds"] for s in drawn])
    assert 0.5 < np.mean(clouds > 0) < 0.95 and clouds[clouds > 0].min() >= 0.15 and clouds.max() <= 0.6
    assert all(s.wild["response"] is None for s in drawn)
    fov = np.array([s.fov_deg for s in drawn])
    assert fov.min() >= 35 and fov.max() <= 100 and fov.min() < 45 and fov.max() > 90
    assert np.abs([s.camera_roll_deg for s in drawn]).max() <= 10
    elev = np.degrees(np.arcsin([s.sun_direction_room()[2] for s in drawn]))
    assert elev.min() >= 10 and elev.max() <= 70
    valid = [check_case(s, p, 0.4, 0.85, indoor=False)["ok"] for s, p in
             (wide.random_outdoor_wide(np.random.default_rng([5150, i]), 256, 192) for i in range(40))]
    assert np.mean(valid) > 0.8


def test_wide_draws_are_valid_after_at_most_a_few_attempts():
    drawn = [draw_case(i, 5150, kind, 256, 8, OBJECTS, "wide") for kind in ("indoor", "outdoor") for i in range(25)]
    assert all(d.validity["ok"] for d in drawn)
    assert np.mean([d.attempts == 1 for d in drawn]) > 0.8
    assert all(d.spec.draw["profile"] == "wide" for d in drawn)


def test_a_profile_a_kind_lacks_is_one_line_error(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "make", str(out), "--kind", "scan", "--profile", "wide"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("sunlit: error: --profile wide") and "scan" in err[-1]
    assert not out.exists()
    assert main(["bench", "make", str(out), "--profile", "wider"]) == 2
    assert not out.exists()


def test_help_explains_the_profile(capsys):
    with pytest.raises(SystemExit):
        main(["bench", "make", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--profile {dev,wide,foliage,cluttered,receivers}" in text and "90210" in text
    assert "only to measure a finished change" in text and "textured boxes standing behind the object" in text


def test_a_tiny_wide_case_end_to_end(tmp_path):
    from sunlit.bench.make import make_benchmark
    summary = make_benchmark(tmp_path, cases=1, seed=11, profile="wide", res=48, samples=1, progress=False)
    assert summary["made"] == 1 and summary["identity_check_failures"] == []
    case = json.loads((tmp_path / "case_000" / "case.json").read_text())
    assert case["profile"] == "wide" and case["attempts"] >= 1 and case["validity"]["ok"]
    assert case["scene_draw"]["profile"] == "wide" and case["checks"]["I_eq_AS_ok"]
    from sunlit.io.images import read_exr
    col, row = json.loads((tmp_path / "case_000" / "gt" / "insert.json").read_text())["pixel"]
    scene = tmp_path / "case_000" / "scene"
    assert read_exr(scene / "depth.exr")[row, col, 0] > 0
    assert read_exr(scene / "normal.exr")[row, col] @ np.asarray(case["up_cam"]) > np.cos(np.radians(15))


@pytest.mark.parametrize("index", [3, 6])
def test_cluttered_profile_is_the_dev_case_with_clutter_behind_the_object(index):
    """--profile cluttered: the dev case's room, pixel, object, material,
    height and turn exactly (its clutter comes from a stream of its own), its
    walls textured, textured boxes standing farther from the camera than the
    object, and the case still valid."""
    dev = draw_case(index, 0, "indoor", 256, 32, OBJECTS, "dev")
    cl = draw_case(index, 0, "indoor", 256, 32, OBJECTS, "cluttered")
    assert cl.pixel == dev.pixel and cl.attempts == dev.attempts and cl.validity["ok"]
    assert (cl.height, cl.rotate_deg, cl.material_kind, cl.material) == \
        (dev.height, dev.rotate_deg, dev.material_kind, dev.material)
    n = len(dev.spec.boxes)
    assert [(b.center, b.size) for b in cl.spec.boxes[:n]] == [(b.center, b.size) for b in dev.spec.boxes]
    extra = cl.spec.boxes[n:]
    assert len(extra) == cl.spec.draw["clutter_boxes"] >= 3
    assert all(b.texture is not None for b in extra) and cl.spec.draw["textured_walls"] >= 3
    cam, P = np.asarray(dev.spec.camera_position)[:2], np.asarray(dev.spec.insert_point)[:2]
    assert all(np.linalg.norm(np.asarray(b.center[:2]) - cam) > np.linalg.norm(P - cam) for b in extra)
