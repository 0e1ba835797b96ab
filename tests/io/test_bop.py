"""BOP and COCO pieces: pycocotools RLE, cam_K (BOP pixel centres), boxes, models_info (silhouettes:
tests/geometry/test_silhouette.py)."""
import numpy as np
import pytest

from sunlit.io import bop


def test_coco_rle_is_pycocotools_own_and_decodes_to_the_mask():
    from pycocotools import mask as coco_mask
    rng = np.random.default_rng(1)
    for _ in range(20):
        r = rng.uniform(size=(7, 11)) > rng.uniform()
        rle = bop.coco_rle(r)
        assert rle["size"] == [7, 11] and isinstance(rle["counts"], str)
        back = {"size": rle["size"], "counts": rle["counts"].encode("ascii")}    # as json.load gives it, bytes
        assert np.array_equal(coco_mask.decode(back).astype(bool), r)
        assert coco_mask.area(back) == r.sum()
        assert bop.rle_matches(rle, r) and not bop.rle_matches(rle, ~r)
    # COCO's uncompressed form (BlenderProc writes it): column-major run lengths, zeros first
    m = np.array([[0, 1, 1], [1, 1, 0]], bool)                     # column-major: 0 1 | 1 1 | 1 0
    assert bop.rle_matches({"size": [2, 3], "counts": [1, 4, 1]}, m)
    assert not bop.rle_matches({"size": [2, 3], "counts": [2, 3, 1]}, m)
    assert not bop.rle_matches({"size": [2, 3], "counts": [1, 4, 2]}, m)          # sums to 7 of 6
    assert not bop.rle_matches({"size": [3, 2], "counts": rle["counts"]}, m)


def test_bop_cam_K_has_pixel_centres_at_integers():
    K = np.array([[500.0, 0, 320.0], [0, 510.0, 240.0], [0, 0, 1]])        # SPEC: centred camera, 640x480
    cam_K = bop.bop_K(K)
    assert cam_K.tolist() == [[500.0, 0, 319.5], [0, 510.0, 239.5], [0, 0, 1]]   # (W - 1) / 2, as BlenderProc
    assert np.array_equal(bop.spec_K(cam_K), K)


def test_category_names_are_the_files_stems():
    assert bop.category_names(["a/ball.ply", "a/suzanne.obj"]) == {1: "ball", 2: "suzanne"}
    assert bop.category_names(["a/x.ply", "a/x.obj"]) == {1: "x.ply", 2: "x.obj"}


def test_mask_bbox():
    m = np.zeros((10, 12), bool)
    m[2:5, 3:9] = True
    assert bop.mask_bbox(m) == [3, 2, 6, 3]
    assert bop.mask_bbox(np.zeros((4, 4), bool)) == [-1, -1, 0, 0]


def test_models_info_of_a_box():
    from sunlit.bench.scans import grid_box
    V, _ = grid_box((10, 0, 0), (30, 40, 120), 100)
    info = bop.models_info(V)
    assert info["diameter"] == pytest.approx(np.sqrt(30 ** 2 + 40 ** 2 + 120 ** 2))
    assert (info["min_x"], info["size_x"], info["size_z"]) == pytest.approx((-5, 30, 120))

