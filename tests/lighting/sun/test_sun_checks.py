"""The physical checks of a sun hypothesis (sunlit.lighting.sun.checks) on the closed-form window room of
test_sun_estimate.py: a floor y = 1 and a back wall z = 6 with a hole, the sun V_TRUE through it."""
import numpy as np
import pytest
from test_sun_estimate import FLOOR_N, HOLE, V_TRUE, window_room

from sunlit.colour import luminance
from sunlit.geometry.directions import normalize
from sunlit.geometry.pixels import valid_geometry
from sunlit.lighting.sun import checks as C
from sunlit.lighting.sun.estimate import PENALISED_CONFIDENCE, apply_checks, estimate_sun
from sunlit.lighting.sun.evidence import gather_evidence
from sunlit.lighting.sun.result import Rival


@pytest.fixture(scope="module")
def ev():
    cam, depth, normal, shading, _, _ = window_room()
    return gather_evidence(cam, depth, normal, shading, FLOOR_N)


def sun(elev_deg, az_deg):
    """Towards the sun at this elevation above the floor (up = -y) and azimuth from +z towards +x."""
    e, a = np.radians(elev_deg), np.radians(az_deg)
    return np.array([np.cos(e) * np.sin(a), -np.sin(e), np.cos(e) * np.cos(a)])


AZ_TRUE = np.degrees(np.arctan2(V_TRUE[0], V_TRUE[2]))
EL_TRUE = np.degrees(np.arcsin(-V_TRUE[1]))


def by_name(checks):
    return {c.name: c for c in checks}


def test_below_horizon_is_the_elevation(ev):
    dirs = np.stack([V_TRUE, sun(-10.0, 20.0), sun(0.5, 20.0), sun(2.0, 20.0)])
    res = C.below_horizon(ev, dirs)
    assert [c.result for c in res] == ["pass", "fail", "fail", "pass"]
    assert [c.value for c in res] == pytest.approx([EL_TRUE, -10.0, 0.5, 2.0], abs=1e-9)
    assert res[0].threshold == C.HORIZON_MARGIN_DEG


def test_lit_vs_shadow_rejects_a_sun_that_shadows_the_patch(ev):
    """Turned 45 degrees, the sun reaches the floor patch only through the solid wall: the patch's rays
    are blocked (agreement 0); the true sun's escape through the hole. The value is the sunlit rays'
    share that escapes."""
    dirs = np.stack([V_TRUE, sun(EL_TRUE, AZ_TRUE + 45.0)])
    true, wrong = C.lit_vs_shadow(ev, dirs)
    assert true.result == "pass" and true.value > 0.8
    assert wrong.result == "fail" and wrong.value < 0.05
    counts = ev.scorer.outcomes(dirs)                      # lit escaped, lit blocked, shadow blocked, escaped
    assert [true.value, wrong.value] == pytest.approx(counts[:, 0] / (counts[:, 0] + counts[:, 1]))
    assert counts[0, 2] >= 4 * counts[0, 3]                # the true sun's shadowed rays meet the wall


def test_shadow_edge_directions_follow_the_azimuth_only(ev):
    """The hole's vertical sides cast edges along the sun's azimuth on the floor: any elevation at the
    true azimuth casts along them (the same value), an azimuth turned by 20 degrees 20 degrees across them
    (on the floor, where the angle is measured)."""
    res = C.shadow_edge_directions(ev, np.stack([V_TRUE, sun(60.0, AZ_TRUE), sun(EL_TRUE, AZ_TRUE + 20.0)]))
    assert res[0].result == "pass" and res[0].value < 1.0
    assert res[1].value == pytest.approx(res[0].value, abs=1e-6)
    assert res[2].result == "fail" and res[2].value == pytest.approx(20.0 + res[0].value, abs=1e-6)
    err = C.edge_direction_errors(ev, V_TRUE[None])[0]
    assert np.nanmin(err) < 0.5                                # the jambs' edges along the azimuth
    assert np.nanmax(err) == pytest.approx(90.0 - AZ_TRUE, abs=0.5)   # the sill's along x, across it


def _blocked_share(ev, v):
    """The share of the clearly sunlit floor's rays that meet the wall z = 6 in view outside the hole,
    :data:`~sunlit.lighting.sun.checks.WALL_MARGIN` of the width inside the frame, the wall's edges and
    the hole's (the wall is fronto-parallel: the hole is a rectangle in the image), among those that meet
    it there or in the hole."""
    cam, depth = ev.camera, ev.depth
    lit = ev.regions.lit & valid_geometry(depth, ev.normal) & (luminance(ev.shading) >= C.CLEARLY_LIT
                                                                 * ev.regions.threshold)
    rows, cols = np.nonzero(lit)
    P = cam.unproject(np.stack([cols + 0.5, rows + 0.5], axis=1), depth[rows, cols])
    Hp = P + ((6.0 - P[:, 2]) / v[2])[:, None] * v
    u, w = cam.project(Hp).T
    m = C.WALL_MARGIN * cam.width
    f, cx, cy = cam.K[0, 0], cam.K[0, 2], cam.K[1, 2]
    hu0, hu1 = f * HOLE[0] / 6 + cx, f * HOLE[1] / 6 + cx
    hv0, hv1 = f * HOLE[2] / 6 + cy, f * HOLE[3] / 6 + cy
    v_floor = f * 1.0 / 6 + cy                       # the wall meets the floor y = 1 there
    framed = (u >= m) & (u < cam.width - m) & (w >= m) & (w < cam.height - m)
    hole = (u >= hu0) & (u < hu1) & (w >= hv0) & (w < hv1)
    near_hole = (u >= hu0 - m) & (u < hu1 + m) & (w >= hv0 - m) & (w < hv1 + m)
    blocked = framed & ~near_hole & (w < v_floor - m)
    opening = framed & hole
    return blocked.sum() / (blocked.sum() + opening.sum())


@pytest.mark.parametrize("v, result", [(V_TRUE, "pass"), (sun(EL_TRUE + 15.0, AZ_TRUE - 25.0), "fail"),
                                       (sun(EL_TRUE - 10.0, AZ_TRUE + 30.0), "fail")])
def test_through_opaque_wall_is_the_share_through_the_seen_wall(ev, v, result):
    check = C.through_opaque_wall(ev, v[None])[0]
    assert check.result == result
    assert check.value == pytest.approx(_blocked_share(ev, v), abs=0.07)   # the hole's edge pixels
    assert (check.value < 0.1) if result == "pass" else (check.value > 0.9)


def test_a_failing_estimate_gives_way_to_its_passing_rival(ev):
    below, turned = sun(-5.0, AZ_TRUE), sun(EL_TRUE, AZ_TRUE - 45.0)
    rivals = [Rival(turned, 0.5, "turned"), Rival(V_TRUE, 0.4, "true")]
    got = apply_checks(ev, below, "test", rivals, 0.9)
    assert np.allclose(got.direction, V_TRUE) and got.source.startswith("true (the estimate failed below_horizon")
    assert got.confidence == PENALISED_CONFIDENCE and not got.all_rejected
    assert [r.source for r, _ in got.rejected] == ["the estimate (test)", "turned"]
    assert got.rejected[0][0].record()["score"] is None          # JSON null, not NaN
    assert {c.name for c in C.failed(got.rejected[1][1])} >= {"lit_vs_shadow", "through_opaque_wall"}
    assert all(c.result != "fail" for c in got.checks)


def test_an_estimate_failing_a_check_of_the_evidence_is_kept_penalised(ev):
    """The evidence checks read the same geometry the estimate came from: a failing estimate keeps its
    direction at most PENALISED_CONFIDENCE confident; its passing rival stays a rival (--sun-side)."""
    turned = sun(EL_TRUE, AZ_TRUE - 45.0)
    got = apply_checks(ev, turned, "test", [Rival(V_TRUE, 0.4, "true")], 0.9)
    assert got.direction is turned and got.source == "test" and got.confidence == PENALISED_CONFIDENCE
    assert [r.source for r in got.rivals] == ["true"] and got.rejected == [] and not got.all_rejected
    assert "lit_vs_shadow" in got.note and "kept" in got.note
    assert apply_checks(ev, turned, "test", [Rival(V_TRUE, 0.4, "true")], 0.2).confidence == 0.2


def test_every_hypothesis_failing_is_said_with_confidence_zero(ev):
    below = sun(-5.0, AZ_TRUE)
    got = apply_checks(ev, below, "test", [Rival(sun(EL_TRUE, AZ_TRUE + 45.0), 0.5, "turned")], 0.9)
    assert got.all_rejected and got.confidence == 0.0 and got.direction is below
    assert "every sun hypothesis fails a physical check" in got.note


def test_the_record_names_each_check():
    cam, depth, normal, shading, _, _ = window_room()
    est = estimate_sun(gather_evidence(cam, depth, normal, shading, FLOOR_N))
    rec = est.record()
    assert [c["name"] for c in rec["sun_checks"]] == ["below_horizon", "lit_vs_shadow", "shadow_edge_directions",
                                                      "through_opaque_wall"]
    assert all(c["result"] == "pass" for c in rec["sun_checks"]) and not rec["sun_all_rejected"]
    assert rec["sun_checks"][0]["value"] == pytest.approx(np.degrees(np.arcsin(-est.direction[1])))
    for r in rec["sun_rejected"]:        # each dropped rival with only its failed checks
        assert r["sun_checks"] and all(c["result"] == "fail" for c in r["sun_checks"])
        assert all(abs(np.array(r["direction"]) @ np.array(q["direction"])) < 0.9999 for q in rec["sun_rivals"])
    assert est.uncertainty() is None and est.warnings() == []


def test_without_checks_nothing_is_dropped():
    cam, depth, normal, shading, _, _ = window_room()
    est = estimate_sun(gather_evidence(cam, depth, normal, shading, FLOOR_N), checks=())
    assert est.checks == [] and est.rejected == [] and est.record()["sun_checks"] == []


def test_uncertain_message_is_one_line_with_the_remedy(ev):
    cam, depth, normal, shading, _, _ = window_room()
    est = estimate_sun(gather_evidence(cam, depth, normal, shading, FLOOR_N))
    from dataclasses import replace
    low = replace(est, confidence=0.31)
    msg = low.uncertainty()
    assert msg.startswith("the sun is uncertain (confidence 0.31") and "\n" not in msg
    assert "--sun-lines XO,YO,XS,YS (a point on an occluder to its shadow's point)" in msg
    assert "--sun-side left|right" in msg and "--sun-dir X,Y,Z" in msg
    assert "XB,YB,XT,YT;XB,YB,XS,YS" in low.uncertainty(method="outdoor")
    assert low.warnings() == [msg]                       # one warning, even when the edges did not refine it
    assert replace(low, refined=False).warnings() == [msg]
    assert "every hypothesis fails" in replace(low, all_rejected=True, confidence=0.0).uncertainty()
    assert normalize(est.direction) @ V_TRUE > 0.999


def test_a_sunlit_surface_faces_the_sun():
    """The back wall (normal (0, 0, -1), facing the camera) painted sunlit: a sun behind it (V_TRUE,
    n . v = -0.8) cannot light it, every one of its sunlit pixels faces away (share 1.0, fail); the sun
    mirrored through the wall (z -> -z, n . v = +0.8) lights it (share 0.0, pass); with fewer than
    FACING_MIN_PIXELS such pixels the check abstains."""
    cam, depth, normal, shading, _, lit = window_room()
    wall = (normal[..., 2] < -0.9) & (depth > 0)
    rows, cols = np.nonzero(wall)
    patch = wall & (np.arange(wall.shape[0])[:, None] < rows.min() + 20) & (np.arange(wall.shape[1])[None] < 60)
    sh = shading.copy()
    sh[patch] = shading[lit].max()
    ev = gather_evidence(cam, depth, normal, sh, FLOOR_N, receiver=normal[..., 1] < -0.9)
    behind, front = V_TRUE, V_TRUE * np.array([1.0, 1.0, -1.0])
    got = C.lit_faces_sun(ev, np.stack([behind, front]))
    assert got[0].result == "fail" and got[0].value == pytest.approx(1.0)
    assert got[1].result == "pass" and got[1].value == pytest.approx(0.0)
    small = wall & (np.arange(wall.shape[0])[:, None] < rows.min() + 6) & (np.arange(wall.shape[1])[None] < 8)
    sh2 = shading.copy()
    sh2[small] = shading[lit].max()
    ev2 = gather_evidence(cam, depth, normal, sh2, FLOOR_N, receiver=normal[..., 1] < -0.9)
    assert C.lit_faces_sun(ev2, behind[None])[0].result == "unknown"
