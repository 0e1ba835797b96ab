"""BOP and COCO pieces: RLE, boxes, models_info, the silhouette of a posed model."""
import numpy as np
import pytest

from sunlit.io import bop


def test_rle_is_column_major_and_starts_with_zeros():
    m = np.array([[0, 1, 1], [1, 1, 0]], bool)
    # column-major: 0,1 | 1,1 | 1,0 -> 0 1 1 1 1 0
    assert bop.rle_encode(m) == {"counts": [1, 4, 1], "size": [2, 3]}
    m2 = np.array([[1, 0], [1, 0]], bool)
    assert bop.rle_encode(m2)["counts"] == [0, 2, 2]
    rng = np.random.default_rng(1)
    for _ in range(20):
        r = rng.uniform(size=(7, 11)) > rng.uniform()
        assert np.array_equal(bop.rle_decode(bop.rle_encode(r)), r)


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


def test_projected_silhouette_reads_pixel_centres():
    from sunlit.pipelines.dataset import projected_silhouette
    K = np.array([[100.0, 0, 32], [0, 100, 24], [0, 0, 1]])
    # a square at z = 1000 mm covering image x in [x0, x0 + 10] and y in [y0, y0 + 8] (continuous)
    for x0, y0 in ((10.25, 5.25), (10.75, 5.75), (3.1, 7.9)):
        X = lambda u: (u - 32) / 100 * 1000
        Y = lambda v: (v - 24) / 100 * 1000
        V = np.array([[X(x0), Y(y0), 1000], [X(x0 + 10), Y(y0), 1000], [X(x0 + 10), Y(y0 + 8), 1000],
                      [X(x0), Y(y0 + 8), 1000]])
        F = np.array([[0, 1, 2], [0, 2, 3]])
        sil = projected_silhouette(V, F, np.eye(3), np.zeros(3), K, 64, 48)
        cols = np.arange(64) + 0.5
        rows = np.arange(48) + 0.5
        want = ((rows[:, None] > y0) & (rows[:, None] < y0 + 8)) & ((cols[None] > x0) & (cols[None] < x0 + 10))
        assert np.array_equal(sil, want), (x0, y0)
