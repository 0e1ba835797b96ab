"""The sun in a light probe (sunlit.lighting.sources.sun_disk): closed forms on drawn probes (a uniform
sky plus a disk of known radiance and size), a clipped disk, two suns, lamps, none, and the real
panoramas' suns against their disks' centres computed independently."""
from pathlib import Path

import numpy as np
import pytest

from sunlit.colour import LUMA
from sunlit.errors import InputFileError
from sunlit.estimation.probe_sun import probe_sun
from sunlit.geometry.directions import angular_error_deg
from sunlit.lighting.envmap.equirect import direction_to_equirect, equirect_to_direction
from sunlit.lighting.envmap.irradiance import irradiance_from_envmap
from sunlit.lighting.sources.sun_disk import fill_from_surroundings, find_sun_disk, without_sun

DATA = Path(__file__).resolve().parents[2] / "data"
SHARED = Path(__file__).resolve().parents[4] / "shared" / "data" / "hdri"
RHO = np.radians(0.53) / 2                       # the sun's angular radius


def unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


def draw_disk(env, direction, rho, radiance, ss=None):
    """``env`` with a disk of angular radius ``rho`` and uniform ``radiance`` drawn in: each pixel near it
    shows the disk over the solid-angle share of its ss x ss sub-pixel directions inside the cap (written from the
    equirect definition, not from the code under test; by default 64 sub-pixels across the disk)."""
    env = env.astype(np.float64).copy()
    H, W = env.shape[:2]
    ss = ss or max(8, int(np.ceil(64 * (180.0 / H) / np.degrees(2 * rho))))
    d = unit(direction)
    u, v = direction_to_equirect(d, W, H)
    reach = int(np.ceil(np.degrees(rho) / (180.0 / H) / max(np.cos(np.arcsin(-d[1])), 0.05))) + 2
    sub = (np.arange(ss) + 0.5) / ss
    for r in range(max(0, int(v) - reach), min(H, int(v) + reach + 1)):
        for c in range(int(u) - 4 * reach, int(u) + 4 * reach + 1):
            uu, vv = np.meshgrid(c % W + sub, r + sub)
            w = np.cos((0.5 - vv / H) * np.pi)             # dOmega per sub-pixel: cos(latitude) du dv
            inside = ((equirect_to_direction(uu, vv, W, H) @ d >= np.cos(rho)) * w).sum() / w.sum()
            env[r, c % W] += inside * (np.asarray(radiance) - env[r, c % W])
    return env.astype(np.float32)


def sky(H=512, L=(0.3, 0.4, 0.6)):
    return np.broadcast_to(np.asarray(L, np.float32), (H, 2 * H, 3)).copy()


@pytest.mark.parametrize("H", [512, 128])
def test_a_disk_on_a_uniform_sky_is_removed_exactly(H):
    """A 0.53 deg disk carrying E = 5 (on a facing surface) on a uniform sky: the removed irradiance is
    (L_d - L_s) pi sin^2 rho, its direction the disk's; the filled map is the sky again, so its
    irradiance (Eq. 2) is the sky's. At 1024 px the disk spans a few pixels; at 256 px (the
    benchmark's probes) it is a fraction of one."""
    d = unit([0.4, -0.6, 0.7])
    Ls = np.array([0.3, 0.4, 0.6])
    Ld = 5.0 / (np.pi * np.sin(RHO) ** 2) * np.array([1.0, 0.9, 0.8])
    env = draw_disk(sky(H, Ls), d, RHO, Ld)
    out, disk, search = without_sun(env)
    assert search.status == "sun" and not disk.clipped
    from sunlit.lighting.envmap.equirect import equirect_directions, equirect_solid_angle
    drawn = ((env - Ls) * (equirect_solid_angle(2 * H, H) * np.maximum(equirect_directions(2 * H, H) @ d, 0))[
        ..., None]).sum(axis=(0, 1))                                         # what the drawing holds
    np.testing.assert_allclose(drawn, (Ld - Ls) * np.pi * np.sin(RHO) ** 2, rtol=3e-3)    # the closed form
    np.testing.assert_allclose(disk.irradiance, drawn, rtol=1e-4)
    assert angular_error_deg(disk.direction, d) < (0.02 if H == 512 else 0.5)
    np.testing.assert_allclose(out, sky(H, Ls), rtol=1e-5)                 # the sky, to float precision
    n = np.array([d, [0, -1.0, 0], [1.0, 0, 0]])
    np.testing.assert_allclose(irradiance_from_envmap(out, n, max_pixels=None),
                               irradiance_from_envmap(sky(H, Ls), n, max_pixels=None), rtol=1e-5)
    rec = disk.record()
    assert rec["solid_angle_sr"] >= 2 * np.pi * (1 - np.cos(RHO)) and rec["pixels"] == disk.mask.sum()


def test_a_disk_on_a_sky_gradient_keeps_the_sky_light():
    """The fill spans the sky around the disk: on a sky brightening towards the horizon the removed
    irradiance is still the disk's to 0.5% and the filled map's irradiance within 0.1% of the sky's."""
    H = 256
    grad = sky(H) * (1.0 + 2.0 * np.cos(np.linspace(0.5, np.pi - 0.5, H) / 1.0))[:, None, None] ** 2
    d = unit([-0.3, -0.35, -0.9])
    Ld = np.full(3, 4.0 / (np.pi * np.sin(RHO) ** 2))
    out, disk, _ = without_sun(draw_disk(grad, d, RHO, Ld))
    Ls = grad[int(direction_to_equirect(d, 2 * H, H)[1])].mean(axis=0)
    np.testing.assert_allclose(disk.irradiance, (Ld - Ls) * np.pi * np.sin(RHO) ** 2, rtol=5e-3)
    n = np.array([d, [0, -1.0, 0]])
    np.testing.assert_allclose(irradiance_from_envmap(out, n, None), irradiance_from_envmap(grad, n, None),
                               rtol=1e-3)


def test_a_clipped_disk_gives_its_centre_and_a_lower_bound():
    """A probe whose sensor clipped: a 2.5 deg plateau at one value over a sky. Flagged clipped, the
    direction the plateau's centre; the irradiance is what was removed (a lower bound)."""
    d = unit([0.2, -0.5, -0.8])
    env = draw_disk(sky(256), d, np.radians(1.25), np.full(3, 300.0), ss=1)
    out, disk, search = without_sun(env)
    assert search.status == "sun" and disk.clipped
    assert angular_error_deg(disk.direction, d) < 0.2
    found, rec = probe_sun(env)
    assert rec.record["irradiance_is_lower_bound"] and found.max() < 1.0
    assert rec.irradiance is None and rec.direction is not None      # the direction is used, not the energy


def test_two_suns_are_an_error_unless_a_direction_picks_one():
    a, b = unit([0.5, -0.5, 0.7]), unit([-0.6, -0.4, -0.7])
    L = np.full(3, 4.0 / (np.pi * np.sin(RHO) ** 2))
    env = draw_disk(draw_disk(sky(256), a, RHO, L), b, RHO, 0.8 * L)
    assert find_sun_disk(env).status == "two suns"
    with pytest.raises(InputFileError, match=r"2 suns.*--sun-dir"):
        probe_sun(env, name="scene/envmap.exr")
    out, found = probe_sun(env, given_direction=unit(b + [0.05, 0, 0]))       # a direction a few deg off
    assert angular_error_deg(found.direction, b) < 0.5
    assert found.record["angle_to_given_deg"] < 5
    ub, vb = direction_to_equirect(b, 512, 256)
    ua, va = direction_to_equirect(a, 512, 256)
    assert out[int(vb), int(ub)].max() < 1.0                              # b removed
    assert out[int(va), int(ua)].max() == env[int(va), int(ua)].max()    # a kept, as a light


def test_no_sun_and_lamps_leave_the_map_as_it_is():
    overcast = sky(128) * np.linspace(2.0, 0.5, 128)[:, None, None]
    out, disk, search = without_sun(overcast)
    assert search.status == "none" and disk is None and np.array_equal(out, overcast)
    lamps = sky(128, (0.05, 0.05, 0.05))          # a dim room, four bulbs of about one strength
    for k, d in enumerate([[0.3, -0.9, 0.3], [-0.3, -0.9, 0.3], [0.3, -0.9, -0.3], [-0.3, -0.9, -0.3]]):
        u, v = direction_to_equirect(unit(d), 256, 128)
        lamps[int(v), int(u)] = 40.0 * (1 + 0.1 * k)
    out, disk, search = without_sun(lamps)
    assert search.status == "lamps" and disk is None and np.array_equal(out, lamps)


def test_a_given_direction_with_no_sun_near_it_removes_nothing_and_warns():
    d = unit([0.4, -0.6, 0.7])
    env = draw_disk(sky(256), d, RHO, np.full(3, 4.0 / (np.pi * np.sin(RHO) ** 2)))
    with pytest.warns(UserWarning, match="left in the envmap"):
        out, found = probe_sun(env, given_direction=unit([-0.4, -0.6, -0.7]))
    assert found.disk is None and found.record["status"] == "not at the given sun"
    assert np.array_equal(out, env)


def test_the_fill_wraps_around_the_seam():
    """A mask across longitude +-pi is filled from both sides: a field linear in the row (constant
    along longitude) comes back exactly."""
    H = 64
    field = np.repeat(np.linspace(1.0, 2.0, H)[:, None], 2 * H, axis=1)[..., None].astype(np.float32)
    mask = np.zeros((H, 2 * H), bool)
    mask[20:30, :3] = mask[20:30, -3:] = True
    np.testing.assert_allclose(fill_from_surroundings(field, mask), field, rtol=1e-5)


def disk_centre(pano):
    """The sun disk's centre, independently: the luminance-weighted centroid on the sphere of the
    pixels above half the peak (as experiments/lights_bench.py checks the detector)."""
    lum = pano[..., :3] @ LUMA
    rows, cols = np.nonzero(lum >= 0.5 * lum.max())
    d = equirect_to_direction(cols + 0.5, rows + 0.5, pano.shape[1], pano.shape[0])
    return unit((d * lum[rows, cols, None]).sum(axis=0))


@pytest.mark.parametrize("name, elevation, energy", [("spruit_sunrise_1k.hdr", 8.0, 0.07),
                                                     ("quarry_01_1k.hdr", 10.1, 4.2)])
def test_the_real_panoramas_suns(name, elevation, energy):
    """Both sunny panoramas: the sun within 0.2 deg of its disk's centre, at its elevation, its energy
    removed (luminance of the removed irradiance), nothing changed away from the disk and halo, and
    what stays near the sun no brighter than the sky around it."""
    from sunlit.io.images import read_image
    pano = read_image(DATA / name)[..., :3]
    out, disk, search = without_sun(pano)
    assert search.status == "sun" and not disk.clipped
    assert angular_error_deg(disk.direction, disk_centre(pano)) < 0.2
    assert np.degrees(np.arcsin(-disk.direction[1])) == pytest.approx(elevation, abs=1.0)
    assert float(disk.irradiance @ LUMA) == pytest.approx(energy, rel=0.1)
    assert np.array_equal(out[~disk.mask], pano[~disk.mask])
    assert (out[disk.mask] @ LUMA).max() < 0.05 * (pano[disk.mask] @ LUMA).max()


def test_a_night_panorama_with_lamps_has_no_sun():
    from sunlit.io.images import read_image
    pano = read_image(DATA / "moonless_golf_1k.hdr")[..., :3]
    out, disk, search = without_sun(pano)
    assert search.status == "lamps" and disk is None and np.array_equal(out, pano)


@pytest.mark.skipif(not SHARED.is_dir(), reason="../shared/data/hdri is not beside the checkout")
@pytest.mark.parametrize("name", ["royal_esplanade_1k.hdr", "piz_compressed.exr"])
def test_the_shared_indoor_panoramas_have_no_sun(name):
    """An indoor hall lit by downlights under a blue-lit ceiling, and a room with ceiling lights and
    windows: lamps, nothing removed."""
    from sunlit.io.images import read_image
    pano = read_image(SHARED / name)[..., :3]
    out, disk, search = without_sun(pano)
    assert disk is None and search.status in ("lamps", "none") and np.array_equal(out, pano)
