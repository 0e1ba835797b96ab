"""``bench make --probe-sun``: the envmap as a light probe shot in sunlight shows it -- the sun's disk
of the true size and energy, hidden where the scene's boxes stand between the probe and the sun."""
import json
from dataclasses import replace

import numpy as np
import pytest

from sunlit.bench.rooms import random_room
from sunlit.bench.synthetic import Box, probe_position_room, probe_sun_disk
from sunlit.geometry.directions import angular_error_deg
from sunlit.lighting.envmap.equirect import equirect_directions, equirect_solid_angle
from sunlit.lighting.sources.sun_disk import without_sun


def _room():
    spec, _ = random_room(np.random.default_rng([0, 7]), 128, 96, 4)     # case 7 of seed 0: the sun in view
    return replace(spec, sun_color=(1.0, 0.9, 0.7))


def _irradiance_drawn(spec, before, after):
    H, W = before.shape[:2]
    v = spec.sun_direction_cam()
    w = equirect_solid_angle(W, H) * np.maximum(equirect_directions(W, H) @ v, 0)
    L = spec.sun_irradiance_rgb() / (np.pi * np.sin(np.radians(spec.sun_angle_deg) / 2) ** 2)
    share = (after - before) / (L - before)                 # the share of each pixel the disk covers
    return (share * L * w[..., None]).sum(axis=(0, 1))


def test_the_disk_carries_the_sun_irradiance():
    """Seen whole (nothing in the way), the drawn disk gives a surface facing it the case's sun
    irradiance (per channel, to 0.1%), and the probe-sun step finds it where the sun is."""
    spec = replace(_room(), boxes=[])
    env = np.full((128, 256, 3), 0.2, np.float32)
    out, info = probe_sun_disk(spec, env)
    assert info["visible_fraction"] == 1.0
    np.testing.assert_allclose(_irradiance_drawn(spec, env, out), spec.sun_irradiance_rgb(), rtol=1e-3)
    np.testing.assert_allclose(info["irradiance_rgb"], spec.sun_irradiance_rgb())
    _, disk, search = without_sun(out)
    assert search.status == "sun" and angular_error_deg(disk.direction, spec.sun_direction_cam()) < 1.0
    np.testing.assert_allclose(disk.irradiance, spec.sun_irradiance_rgb(), rtol=1e-3)


def test_a_box_in_front_of_the_probe_hides_the_sun_or_half_of_it():
    spec = replace(_room(), boxes=[])
    p, v = probe_position_room(spec), spec.sun_direction_room()
    wall = Box(center=tuple(p + 1.0 * v), size=(0.3, 0.3, 0.3))
    assert probe_sun_disk(replace(spec, boxes=[wall]), np.zeros((64, 128, 3)))[1]["visible_fraction"] == 0.0
    # a thin plate across the sun's path ten metres away, its edge through the disk's axis: half hidden
    k = int(np.argmax(np.abs(v)))
    j = [a for a in range(3) if a != k][0]
    hit = p + 10.0 * v                            # where the axis crosses the plate's plane
    c, size = hit.copy(), np.full(3, 4.0)
    c[j] += 2.0                                   # the plate spans hit_j .. hit_j + 4 along axis j
    size[k] = 1e-4
    frac = probe_sun_disk(replace(spec, boxes=[Box(center=tuple(c), size=tuple(size))]),
                          np.zeros((64, 128, 3)))[1]["visible_fraction"]
    assert frac == pytest.approx(0.5, abs=0.02)


def test_bench_make_probe_sun_keeps_the_render_without_it(tmp_path):
    """The same case with and without ``--probe-sun`` (same seed): only envmap.exr differs, by the
    disk; gt/envmap_without_sun.exr is the plain case's envmap."""
    import bpy  # noqa: F401

    from sunlit.bench.make import make_benchmark
    from sunlit.io.images import read_image
    for name, flag in (("plain", False), ("probe", True)):
        assert make_benchmark(tmp_path / name, cases=1, seed=0, res=48, samples=2, progress=False,
                              probe_sun=flag)["made"] == 1
    plain, probe = tmp_path / "plain" / "case_000", tmp_path / "probe" / "case_000"
    info = json.loads((probe / "case.json").read_text())["probe_sun"]
    assert json.loads((plain / "case.json").read_text())["probe_sun"] is None
    assert info["angle_deg"] == 0.53 and 0.0 <= info["visible_fraction"] <= 1.0
    np.testing.assert_array_equal(read_image(probe / "gt" / "envmap_without_sun.exr"),
                                  read_image(plain / "scene" / "envmap.exr"))
    np.testing.assert_array_equal(read_image(probe / "scene" / "image.exr"), read_image(plain / "scene" / "image.exr"))
    assert not (plain / "gt" / "envmap_without_sun.exr").exists()
