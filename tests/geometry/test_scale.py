"""The metric scale from one photo (issue 16, item 5): a height reference in closed form, the ceiling
cue on a layout with known distances, the inverse-variance combination, and bad input."""
import json

import numpy as np
import pytest

from sunlit.errors import ParameterError
from sunlit.geometry.camera import Camera, K_from_fov
from sunlit.geometry.plane import Plane
from sunlit.geometry.scale import (
    CAMERA_HEIGHT_PRIOR,
    ROOM_HEIGHT_PRIOR,
    ceiling_cue,
    combine,
    estimate_camera_height,
    prior_cue,
    reference_cue,
)

CAM = Camera(K=K_from_fov(160, 120, 60.0), width=160, height=120)
TILT = np.radians(25.0)
UP = np.array([0.0, -np.cos(TILT), -np.sin(TILT)])       # the camera looks 25 deg down
AHEAD = np.cross(UP, np.array([1.0, 0.0, 0.0]))         # horizontal, into the view


def pole(h, foot_xy=(0.4, 3.0), height=0.75):
    """Continuous pixels of a vertical pole's foot and top: the foot ``foot_xy`` (right, ahead) metres
    from the camera's foot point on a floor ``h`` below."""
    F = -h * UP + foot_xy[0] * np.array([1.0, 0, 0]) + foot_xy[1] * AHEAD
    return CAM.project(F), CAM.project(F + height * UP)


def test_a_height_reference_gives_the_camera_height_exactly():
    """Closed form: the floor assumed 1 unit below, the pole's 0.75 m over its measured height in those
    units is the true 1.37 m."""
    for h, foot in ((1.37, (0.4, 3.0)), (1.62, (-0.8, 4.5)), (0.9, (0.0, 2.0))):
        foot_px, top_px = pole(h, foot)
        c = reference_cue(CAM, Plane(point=-UP, normal=UP), foot_px, top_px, 0.75)
        assert c.height == pytest.approx(h, rel=1e-9)
        assert 0.01 <= c.sigma < 0.1                  # half a pixel on a 160 px image
    # the floor's assumed distance does not matter
    foot_px, top_px = pole(1.37)
    c = reference_cue(CAM, Plane(point=-2.5 * UP, normal=UP), foot_px, top_px, 0.75)
    assert c.height == pytest.approx(1.37, rel=1e-9)


def test_clicked_references_are_combined_with_the_prior():
    """Two poles clicked to the pixel (integers are centres): within their stated spread of the truth,
    and they pull the estimate from the prior's 1.6 m to the true 1.3 m."""
    h = 1.3
    refs = []
    for foot in ((0.4, 3.0), (-0.6, 2.4)):
        f, t = pole(h, foot, height=1.0)
        f, t = np.floor(f) + 0.5, np.floor(t) + 0.5
        refs.append((*f, *t, 1.0))
    est = estimate_camera_height(CAM, UP, references=refs)
    assert est.source == "prior + height reference" and len(est.cues) == 3
    for c in est.cues[1:]:
        assert abs(np.log(c.height / h)) < 3 * c.sigma
    assert abs(est.height / h - 1) < 0.05
    assert est.sigma < CAMERA_HEIGHT_PRIOR[1]
    json.dumps(est.to_json())
    # a calibrated (not known) camera widens the references' spread
    loose = estimate_camera_height(CAM, UP, references=refs, focal_source="vanishing points")
    assert all(a.sigma > b.sigma for a, b in zip(loose.cues[1:], est.cues[1:]))


def test_combination_is_the_inverse_variance_mean_of_the_logs():
    a, b = prior_cue(1.6, 0.1), prior_cue(1.4, 0.05)
    h, s = combine([a, b])
    w = np.array([100.0, 400.0])
    assert h == pytest.approx(np.exp((w @ np.log([1.6, 1.4])) / w.sum()), rel=1e-12)
    assert s == pytest.approx(1 / np.sqrt(500.0), rel=1e-12)
    assert estimate_camera_height(CAM, UP).height == pytest.approx(CAMERA_HEIGHT_PRIOR[0])
    assert estimate_camera_height(CAM, UP, given=1.45).source == "--camera-height"


def test_ceiling_cue_from_the_layouts_floor_and_ceiling(box_room):
    """A layout with the analytic room's faces (floor 1.5, ceiling 1.2: a 2.7 m room) and 5% of the
    pixels on the ceiling: the camera's share of the room's height times the 2.6 m prior."""
    from types import SimpleNamespace
    labels = box_room.labels.copy()
    labels[:int(0.05 * labels.shape[0]) + 1] = 1
    lay = SimpleNamespace(labels=labels, distances=box_room.distances * (1.6 / 1.5))   # any common scale
    c = ceiling_cue(lay)
    assert c.height == pytest.approx(ROOM_HEIGHT_PRIOR[0] * 1.5 / 2.7, rel=1e-9)
    assert c.detail["camera_share_of_room"] == pytest.approx(1.5 / 2.7, rel=1e-9)
    assert ceiling_cue(SimpleNamespace(labels=box_room.labels, distances=box_room.distances)) is None  # unseen


def test_bad_references_are_refused():
    foot_px, top_px = pole(1.4)
    floor = Plane(point=-UP, normal=UP)
    with pytest.raises(ParameterError, match="height reference 2: the top .* is not above its foot"):
        reference_cue(CAM, floor, top_px, foot_px, 0.75, index=2)
    horizon_px = CAM.project(AHEAD * 10.0 + 0.5 * UP)          # above the horizon
    with pytest.raises(ParameterError, match="at or above the horizon"):
        reference_cue(CAM, floor, horizon_px, top_px, 0.75)
    with pytest.raises(ParameterError, match="must be positive"):
        reference_cue(CAM, floor, foot_px, top_px, 0.0)


def test_height_refs_on_the_command_line(tmp_path, capsys, box_room):
    """`sunlit calibrate --height-refs` on the analytic room (true camera height 1.5 m): a wall edge of
    known height clicked to the pixel moves the scale from the prior to within 5% of the truth; bad
    references are one-line errors with exit status 2."""
    from sunlit.cli import main
    from sunlit.io.images import write_image
    photo = tmp_path / "room.png"
    write_image(photo, np.clip(box_room.image, 0, 1))
    # a point 1.0 m up the back wall (layout face 4) and its foot on the floor, from the true geometry
    cam = box_room.camera
    n4, d4 = box_room.normals[4], box_room.distances[4]
    F = -1.5 * box_room.up + d4 * n4 + 0.3 * box_room.rotation[:, 0]
    f, t = cam.project(F), cam.project(F + 1.0 * box_room.up)
    assert box_room.labels[int(f[1]) - 2, int(f[0])] == 4 and box_room.labels[int(t[1]), int(t[0])] == 4
    fi, ti = np.floor(f), np.floor(t)                 # clicked: integer pixels are centres
    refs = f"{fi[0]:g},{fi[1]:g},{ti[0]:g},{ti[1]:g},1.0"
    assert main(["calibrate", str(photo), "--height-refs", refs]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["camera_height_estimate"]["source"] == "prior + height reference"
    assert abs(rec["camera_height"] / 1.5 - 1) < 0.05
    ref = rec["camera_height_estimate"]["cues"][1]
    assert abs(ref["height"] / 1.5 - 1) < 0.06 and ref["height"] < rec["camera_height"] < CAMERA_HEIGHT_PRIOR[0]
    assert main(["calibrate", str(photo)]) == 0
    assert json.loads(capsys.readouterr().out)["camera_height"] == pytest.approx(CAMERA_HEIGHT_PRIOR[0])
    # foot and top swapped: the calibrated camera cannot measure it; left out, said, the prior kept
    assert main(["calibrate", str(photo), "--height-refs", f"{ti[0]:g},{ti[1]:g},{fi[0]:g},{fi[1]:g},1.0"]) == 0
    out = capsys.readouterr()
    assert "warning: height reference 1: the top" in out.err and "(left out)" in out.err
    rec = json.loads(out.out)
    assert rec["camera_height_estimate"]["source"] == "prior" and len(rec["camera_height_estimate"]["notes"]) == 1
    for bad, msg in ((["--height-refs", "1,2,3"], "5 finite numbers"),
                     (["--height-refs", refs, "--camera-height", "1.5"], "not both"),
                     (["--height-refs", f"{fi[0]:g},{fi[1]:g},{ti[0]:g},{ti[1]:g},0"], "must be")):
        assert main(["calibrate", str(photo), *bad]) == 2
        err = capsys.readouterr().err.strip()
        assert msg in err and len(err.splitlines()) == 1
