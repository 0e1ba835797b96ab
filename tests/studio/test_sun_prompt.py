"""The studio asks for one sun line when the estimated sun is uncertain (issue 27, item 7): the sun
overlay of a scene folder without lighting.json's sun carries the estimate's confidence and physical
checks, and below the confidence threshold the prompt the page shows."""
import json
import shutil
from pathlib import Path

import pytest

from sunlit.lighting.sun import estimate as sun_estimate

STATIC = Path(__file__).resolve().parents[2] / "sunlit" / "studio" / "static"


def _open_without_given_sun(st, client, name):
    src = st.root / "demo"
    dst = st.root / name
    shutil.copytree(src, dst)
    light = json.loads((dst / "lighting.json").read_text())
    light.pop("sun_direction")
    (dst / "lighting.json").write_text(json.dumps(light))
    r = client.post("/api/open", json={"path": name})
    assert r.status_code == 200, r.text
    return r.json()["overlays"]["sun"]


@pytest.mark.parametrize("confident, asks", [(1.01, True), (0.0, False)])
def test_an_uncertain_estimate_asks_for_one_sun_line(studio, monkeypatch, confident, asks):
    st, client, _ = studio
    monkeypatch.setattr(sun_estimate, "CONFIDENT", confident)
    sun = _open_without_given_sun(st, client, f"demo_nosun_{asks}")
    est = sun["estimate"]
    assert sun["source"].startswith("estimated") and 0.0 <= est["confidence"] <= 1.0
    assert [c["name"] for c in est["checks"]] == ["below_horizon", "lit_vs_shadow", "shadow_edge_directions",
                                                  "through_opaque_wall"]
    if asks:
        # why: the confidence, or (the estimate itself failing a check) every hypothesis rejected
        rejected = any(c["result"] == "fail" for c in est["checks"])
        why = "every hypothesis fails a physical check" if rejected else f"confidence {est['confidence']:.2f}"
        assert sun["prompt"].startswith(f"The sun is uncertain ({why})")
        assert 'the tool "sun line"' in sun["prompt"] and "its shadow falls" in sun["prompt"]
    else:
        assert "prompt" not in sun


def test_a_given_sun_asks_nothing(studio, monkeypatch):
    st, client, _ = studio
    monkeypatch.setattr(sun_estimate, "CONFIDENT", 1.01)
    r = client.post("/api/open", json={"path": "demo"})
    assert r.json()["overlays"]["sun"]["source"] == "lighting.json" and "prompt" not in r.json()["overlays"]["sun"]


def test_the_page_shows_the_prompt_until_a_sun_line_is_drawn():
    html = (STATIC / "index.html").read_text()
    js = (STATIC / "studio.js").read_text()
    assert '<p id="sun-prompt" class="prompt" hidden></p>' in html
    assert 'value="sunline"' in html                         # the tool the prompt names
    assert 'ask.hidden = !(prompt && state.sunLines.length === 0' in js
