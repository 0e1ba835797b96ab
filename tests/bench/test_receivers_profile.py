"""`bench make --profile receivers` (issue 32 item 4): every draw is valid, the dev profile's draws
are untouched (the block comes from a stream of its own), and the block stands where the object's
shadow falls: a sun ray from the object's top, followed away from the sun, meets the block before
it meets the floor, so the shadow falls partly on the wall or step."""
from pathlib import Path

import numpy as np
import pytest

from sunlit.bench.make import draw_case
from sunlit.bench.receivers import MAX_ELEVATION_DEG
from sunlit.cli import main

OBJECTS = {k: [Path(f"{k}.obj")] for k in ("sphere", "bunny", "suzanne", "extra")}


def _meets_block_before_floor(spec, block, origin):
    """Whether the ray from ``origin`` along -sun (room frame) enters ``block`` before the floor z = 0."""
    d = -spec.sun_direction_room()
    t_floor = -origin[2] / d[2]
    o, dl = block.to_local(origin), block.rotate_to_local(d)
    s = np.asarray(block.size) / 2
    with np.errstate(divide="ignore"):
        t0, t1 = (-s - o) / dl, (s - o) / dl
    near, far = np.minimum(t0, t1).max(), np.maximum(t0, t1).min()
    return bool(far >= max(near, 0.0) and near < t_floor)


@pytest.mark.parametrize("index", range(10))
def test_the_shadow_falls_partly_on_the_block(index):
    drawn = draw_case(index, 0, "indoor", 256, 8, OBJECTS, "receivers")
    spec, r = drawn.spec, drawn.spec.draw["receiver"]
    assert drawn.validity["ok"]
    v = spec.sun_direction_room()
    assert np.degrees(np.arcsin(v[2])) <= MAX_ELEVATION_DEG
    block = spec.boxes[-1]
    P = np.asarray(spec.insert_point)
    # the near face just beyond the footprint: the footprint check passes, and the gap is what was drawn
    assert drawn.validity["footprint"]["clearance"] >= drawn.validity["footprint"]["radius"]
    assert r["distance"] - drawn.validity["footprint"]["radius"] == pytest.approx(r["gap"])
    top = P + [0.0, 0.0, 0.95 * drawn.height]
    assert _meets_block_before_floor(spec, block, top)


def test_dev_draws_do_not_see_the_profile():
    dev = draw_case(3, 0, "indoor", 256, 8, OBJECTS, "dev")
    rec = draw_case(3, 0, "indoor", 256, 8, OBJECTS, "receivers")
    assert dev.spec.draw is None and len(rec.spec.boxes) >= 1 and rec.spec.draw["receiver"]["kind"] in ("wall", "step")


def test_receivers_is_an_indoor_profile(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "make", str(out), "--kind", "outdoor", "--profile", "receivers"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("sunlit: error: --profile receivers") and not out.exists()
