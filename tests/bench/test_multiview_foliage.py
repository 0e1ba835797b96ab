"""`bench make --kind multiview --profile foliage` (issue 29 item 1) and `bench run --method
rich-intrinsics` (item 6) on one tiny case (128 x 96, 8 views, 4 samples):

- the ground under the foliage is in shadow in the true sun layer (0 there), found by tracing the sun
  ray through the cards' leaf masks in numpy, and lit through the holes between the leaves; the sun with
  the proxy's casters alone (``shading_sun_proxy``) lights it: the proxy geometry holds no foliage;
- the building behind the cameras is in no view (no true pixel's point lies in it), and its shadow is in
  a view's true sun layer.

`bench run --method rich-intrinsics` needs a case COLMAP registers (not this 128 px one): its numbers are
recomputed from the layers it saved by experiments/multiview_run_check.py on a made benchmark."""

import bpy  # noqa: F401  (a hard dependency: fail, do not skip, if it is broken)
import numpy as np
import pytest

from sunlit.bench.multiview import foliage_courtyard, make_multiview_case, view_spec
from sunlit.cli import main
from sunlit.io.images import read_image
from sunlit.io.scene_folder import load_scene_folder

RES, VIEWS = 128, 8
# a pixel and its filter's reach (Cycles' 1.5 px wide filter round its centre), densely enough that no gap
# between leaves slips through
OFFSETS = [(dx, dy) for dx in np.linspace(-0.25, 1.25, 6) for dy in np.linspace(-0.25, 1.25, 6)]


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    root = tmp_path_factory.mktemp("mvfoliage")
    checks = make_multiview_case(root / "case_000", 0, 5, RES, 4, VIEWS, profile="foliage")
    rng = np.random.default_rng([5, 0, 13])
    spec, placements, proxy, extra = foliage_courtyard(rng, RES, RES * 3 // 4, 4, VIEWS)
    return root, checks, spec, placements, extra


def _ground_points(vs, pix, offsets):
    """Per offset: the ground point (z = 0, room frame) each pixel of ``pix`` (flat indices) sees through
    (col + dx, row + dy) (nan where the ray goes up)."""
    cam, M = vs.camera(), vs.world_to_camera()
    C = np.asarray(vs.camera_position, float)
    cols, rows = pix % vs.width, pix // vs.width
    out = []
    for dx, dy in offsets:
        d = cam.rays(np.stack([cols + dx, rows + dy], 1).astype(float)) @ M[:3, :3]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(d[:, 2] < -1e-6, -C[2] / d[:, 2], np.nan)
        out.append(C + d * t[:, None])
    return out


def _dense(vs, spec, pix, blockers, clear, offsets=OFFSETS):
    """Of the pixels ``pix``: those whose every ray (over ``offsets``) meets ground that the camera sees
    past every card, from where the whole sun disk is hidden by ``blockers`` (boxes, cards) and none
    of it by ``clear`` (boxes, cards); ``blockers`` None: no part of the disk hidden by anything."""
    sun = spec.sun_direction_room()
    C = np.asarray(vs.camera_position, float)
    keep = np.ones(len(pix), bool)
    for P in _ground_points(vs, pix, offsets):
        ok = np.all(np.isfinite(P), axis=1)
        keep &= ok
        Q = np.where(ok[:, None], P, 0.0)
        for c in spec.cards:
            keep &= ~c.blocks(Q, C - Q)
        if blockers is not None:
            keep &= _blocked(Q, sun, *blockers)[0]
        keep &= ~_blocked(Q, sun, *clear, every=any)[0]
    return pix[keep]


def _ground_pixels(vs, tf):
    return np.nonzero((np.abs(tf.normal.reshape(-1, 3) @ vs.up_cam() - 1) < 1e-3)
                       & (tf.depth.reshape(-1) > 0))[0]


def _sun_disk(sun, angle_deg=0.53):
    """The sun's centre and four points on its rim (the penumbra: leaves 2.4 m up blur 2 cm)."""
    t1 = np.cross(sun, [0.0, 0.0, 1.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(sun, t1)
    r = np.tan(np.radians(angle_deg) / 2)
    return [sun] + [(sun + r * a) / np.linalg.norm(sun + r * a) for a in (t1, -t1, t2, -t2)]


def _blocked(P, sun, boxes=(), cards=(), every=all):
    """Whether the sun (``every`` of its disk's five rays: all, any) is hidden from each point."""
    from sunlit.bench.casters import sun_blocked
    ok = np.all(np.isfinite(P), axis=1)
    hits = []
    for d in _sun_disk(sun):
        hit = np.zeros(len(P), bool)
        hit[ok] = sun_blocked(P[ok], d, boxes, cards)
        hits.append(hit)
    return (np.all(hits, 0) if every is all else np.any(hits, 0)), ok


def _view_maps(root, k):
    d = root / "case_000" / "truth" / f"view_{k:02d}"
    tf = load_scene_folder(d)
    return tf, read_image(d / "shading_sun_proxy.exr")


def test_foliage_shadows_are_in_the_truth_and_not_in_the_proxy(case):
    root, _, spec, placements, extra = case
    sun = spec.sun_direction_room()
    E_cos = spec.sun_irradiance_rgb().mean() * sun[2] / np.pi          # the ground's normal is +Z
    s_u, p_u, lit = [], [], []
    for k, pl in enumerate(placements):
        vs = view_spec(spec, pl)
        tf, S_proxy = _view_maps(root, k)
        g = _ground_pixels(vs, tf)
        P = _ground_points(vs, g, [(0.5, 0.5)])[0]
        leaf = _blocked(P, sun, (), spec.cards)[0] & ~_blocked(P, sun, spec.boxes)[0]
        under = _dense(vs, spec, g[leaf], ((), spec.cards), (spec.boxes, ()))
        free = g[~_blocked(P, sun, spec.boxes, spec.cards, every=any)[0]][::7]
        free = _dense(vs, spec, free, None, (spec.boxes, spec.cards))
        Ss, Sp = tf.shading_sun.reshape(-1, 3).mean(1) / E_cos, S_proxy.reshape(-1, 3).mean(1) / E_cos
        s_u.append(Ss[under])
        p_u.append(Sp[under])
        lit.append(Ss[free])
    s_u, p_u, lit = np.concatenate(s_u), np.concatenate(p_u), np.concatenate(lit)
    assert s_u.size >= 5, "too few ground pixels under the foliage to test"    # 5 at 128 px; 240 px: hundreds
    # under the leaves: the true sun visibility is 0; the proxy's casters alone leave them in sun
    assert np.median(s_u) < 0.01 and np.percentile(s_u, 90) < 0.05
    assert np.percentile(p_u, 5) > 0.9
    # the ground beyond every caster is fully lit (E cos / pi), so 0 above is the leaves' doing
    assert lit.size > 100 and abs(np.median(lit) - 1) < 0.05


def test_the_building_behind_the_cameras_shadows_a_view_and_is_in_none(case):
    root, checks, spec, placements, extra = case
    b = extra["building"]
    sun = spec.sun_direction_room()
    others = [x for x in spec.boxes if x is not b]
    E_cos = spec.sun_irradiance_rgb().mean() * sun[2] / np.pi
    assert checks["building_pixels_seen"] == 0
    s, p = [], []
    for k, pl in enumerate(placements):
        vs = view_spec(spec, pl)
        tf, S_proxy = _view_maps(root, k)
        M = vs.world_to_camera()
        m = tf.depth > 0
        X = tf.camera.unproject(tf.camera.pixel_grid()[m], tf.depth[m])
        local = np.abs(b.to_local((X - M[:3, 3]) @ M[:3, :3])) <= np.asarray(b.size) / 2 + 0.05
        assert not np.all(local, axis=1).any(), f"view {k} sees the building"
        g = _ground_pixels(vs, tf)
        P = _ground_points(vs, g, [(0.5, 0.5)])[0]
        cand = g[_blocked(P, sun, [b])[0]][::5]
        sel = _dense(vs, spec, cand, ([b], ()), (others, spec.cards))
        s.append(tf.shading_sun.reshape(-1, 3).mean(1)[sel] / E_cos)
        p.append(S_proxy.reshape(-1, 3).mean(1)[sel] / E_cos)
    s, p = np.concatenate(s), np.concatenate(p)
    assert s.size >= 50
    assert np.percentile(s, 95) < 0.02           # in the building's shadow in the truth
    assert np.percentile(p, 5) > 0.9             # and lit with the proxy's casters alone


@pytest.mark.parametrize("argv, message", [
    (["bench", "make", "OUT", "--kind", "indoor", "--profile", "foliage"], "--profile foliage"),
    (["bench", "run", "DIR", "--method", "projective", "--no-probe"], "--no-probe"),
    (["bench", "make", "OUT", "--kind", "outdoor", "--views", "5"], "--views"),
])
def test_foliage_and_probe_options_refused_elsewhere(tmp_path, capsys, argv, message):
    argv = [str(tmp_path / a) if a in ("OUT", "DIR") else a for a in argv]
    (tmp_path / "DIR").mkdir()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "OUT").exists()
