"""`sunlit intrinsics --gray-card / --gray-card-reflectance / --white-balance` user mistakes: one line
'sunlit: error: ...' naming the flag, exit status 2, nothing written and the photos untouched - before
any reconstruction (the request's checks). The card's run-time checks (its view, its boxes against the
photo and the proxy) are in tests/pipelines/test_rich_intrinsics.py and
tests/lighting/multiview/test_multiview_colour.py."""
import numpy as np
import pytest

from sunlit.cli import main
from sunlit.io.images import write_image
from sunlit.options.commands import IntrinsicsRequest, check_gray_card


@pytest.fixture
def photos(tmp_path):
    d = tmp_path / "photos"
    d.mkdir()
    for k in range(3):
        write_image(d / f"v{k}.png", np.full((24, 32, 3), 0.3 + 0.1 * k, np.float32))
    return d


def _one_error(capsys, photos, *extra):
    before = sorted((p.name, p.read_bytes()) for p in photos.iterdir())
    out = photos.parent / "layers"
    code = main(["intrinsics", str(photos), "--sky", "perez", "--sun", "auto", "--no-progress", *extra,
                 "-o", str(out)])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("sunlit: error:"), err
    assert not out.exists() and sorted(p.name for p in photos.parent.iterdir()) == ["photos"]
    assert sorted((p.name, p.read_bytes()) for p in photos.iterdir()) == before
    return lines[0]


@pytest.mark.parametrize("card, words", [
    ("v0.png:1,2,3", ["--gray-card must be VIEW:X0,Y0,X1,Y1:X0,Y0,X1,Y1"]),
    ("v0.png:1,2,30,40", ["--gray-card must be"]),
    ("v0.png:0,0,10,10:v1.png:a,b,c,d", ["--gray-card (the box in shadow) must be 4 finite numbers"]),
    ("v0.png:0,0,10,10:nan,0,10,10", ["--gray-card (the box in shadow)"]),
    ("v0.png:0,0,10,10:5,5,20,20", ["--gray-card", "overlap"]),
    ("v0.png:10,0,5,10:20,20,30,30", ["--gray-card", "the box in the sun 10,0,5,10", "x1 >= x0 + 2"]),
    ("v0.png:-4,0,5,10:20,20,30,30", ["--gray-card", "0 <= x0"]),
    ("v0.png:0,0,1e12,10:20,20,30,30", ["--gray-card (the box in the sun)", "within"]),
    (":0,0,10,10:20,20,30,30", ["--gray-card must be"]),
])
def test_bad_gray_card_is_one_line(capsys, photos, card, words):
    line = _one_error(capsys, photos, "--gray-card", card)
    for w in words:
        assert w in line, line


@pytest.mark.parametrize("extra, words", [
    (["--gray-card", "v0.png:0,0,4,4:8,8,12,12", "--sun-irradiance", "2"], "give --gray-card or --sun-irradiance"),
    (["--gray-card", "v0.png:0,0,4,4:8,8,12,12", "--white-balance", "daylight"], "give --gray-card or --white"),
    (["--gray-card-reflectance", "0.18"], "--gray-card-reflectance needs --gray-card"),
    (["--gray-card", "v0.png:0,0,4,4:8,8,12,12", "--gray-card-reflectance", "1.5"], "in (0, 1]"),
    (["--gray-card", "v0.png:0,0,4,4:8,8,12,12", "--gray-card-reflectance", "0.2,0.2"], "R,G,B"),
    (["--gray-card", "v0.png:0,0,4,4:8,8,12,12", "--gray-card-reflectance", "0"], "--gray-card-reflectance"),
    (["--white-balance", "grey-world"], "--white-balance"),
])
def test_gray_card_options_that_do_not_go_together(capsys, photos, extra, words):
    assert words in _one_error(capsys, photos, *extra)


def test_the_card_reads_back_as_written_and_the_modes():
    card = check_gray_card("--gray-card", " a b.jpg :10,20,30.5,40:c.jpg:1,2,3,4")
    assert (card.sun_view, card.sun_box, card.shadow_view, card.shadow_box) == \
        ("a b.jpg", (10, 20, 30.5, 40), "c.jpg", (1, 2, 3, 4))
    assert check_gray_card("--gray-card", str(card)) == card
    one = check_gray_card("--gray-card", "a.jpg:0,0,4,4:8,8,12,12")
    assert one.shadow_view == "a.jpg" and str(one) == "a.jpg:0,0,4,4:8,8,12,12"
    base = {"photos": "p", "output": "o", "sky": "perez", "sun": "auto"}
    assert IntrinsicsRequest.of(**base).white_balance_mode == "daylight"
    assert IntrinsicsRequest.of(**base, sun_irradiance=2.0).white_balance_mode == "none"
    assert IntrinsicsRequest.of(**base, sun_irradiance=2.0, white_balance="daylight").white_balance_mode == "daylight"
    r = IntrinsicsRequest.of(**base, gray_card=str(one))
    assert r.white_balance_mode == "gray card" and r.card_reflectance == (0.18, 0.18, 0.18)
    assert IntrinsicsRequest.of(**base, gray_card=one, gray_card_reflectance="0.2,0.18,0.16").card_reflectance == \
        (0.2, 0.18, 0.16)
