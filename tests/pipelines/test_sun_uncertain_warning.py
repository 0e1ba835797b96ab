"""Below confidence 0.5 the sun's estimate warns in one line naming the one-line remedy (issue 27, item
7): ``sunlit sun`` (indoor and outdoor lists) on stderr with exit 0, and the step ``sunlit insert`` runs
(:func:`sunlit.estimation.sun.scene_sun`); a confident estimate warns nothing."""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "lighting" / "sun"))
from test_sun_estimate import window_room

from sunlit.cli import main
from sunlit.errors import SunlitWarning
from sunlit.estimation.sun import scene_sun
from sunlit.geometry.plane import plane_at
from sunlit.io.scene_folder import SceneFolder, load_scene_folder, write_scene_folder


def _scene(folder, wall: bool):
    """The closed-form window room; without its wall (depth unknown there) nothing in view tells the sun
    from its mirror image, so the estimate is uncertain (confidence 0)."""
    cam, depth, normal, shading, image, _ = window_room()
    if not wall:
        depth = np.where(normal[..., 1] < -0.5, depth, 0.0).astype(np.float32)
    write_scene_folder(folder, SceneFolder(path=None, image=image, camera=cam, depth=depth, normal=normal,
                                           shading=shading))
    return folder


@pytest.mark.parametrize("method, remedy", [
    ("projective", "--sun-lines XO,YO,XS,YS (a point on an occluder to its shadow's point)"),
    ("outdoor", "--sun-lines XB,YB,XT,YT;XB,YB,XS,YS")])
def test_an_uncertain_sun_warns_in_one_line_with_the_remedy(tmp_path, capsys, method, remedy):
    scene = _scene(tmp_path / "scene", wall=False)
    rc = main(["sun", "--scene", str(scene), "--at", "120,170", "--method", method,
               *(["--no-sky-sun"] if method == "outdoor" else [])])
    out, err = capsys.readouterr()
    assert rc == 0, err
    rec = json.loads(out)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"sunlit: warning: the sun is uncertain (confidence {rec['sun_confidence']:.2f}")
    assert rec["sun_confidence"] < 0.5
    assert remedy in lines[0] and "--sun-side left|right" in lines[0] and "--sun-dir X,Y,Z" in lines[0]
    assert [c["name"] for c in rec["sun_checks"]][0] == "below_horizon"


def test_a_confident_sun_warns_nothing(tmp_path, capsys):
    scene = _scene(tmp_path / "scene", wall=True)
    rc = main(["sun", "--scene", str(scene), "--at", "120,170"])
    out, err = capsys.readouterr()
    assert rc == 0 and err.strip() == "", err
    rec = json.loads(out)
    assert rec["sun_confidence"] >= 0.5 and all(c["result"] == "pass" for c in rec["sun_checks"])


@pytest.mark.parametrize("outdoor", [False, True])
def test_the_insertions_sun_step_warns_once(tmp_path, outdoor):
    sc = load_scene_folder(_scene(tmp_path / "scene", wall=False))
    plane = plane_at(sc.camera, sc.depth, sc.normal, (120.5, 170.5))[0]
    with pytest.warns(SunlitWarning) as got:
        est = scene_sun(sc, plane, outdoor=outdoor, sky_sun=False)
    msgs = [str(w.message) for w in got]
    assert len(msgs) == 1 and msgs[0].startswith(f"the sun is uncertain (confidence {est.confidence:.2f}")
    assert ("XB,YB,XT,YT" in msgs[0]) == outdoor
