"""The sun from the views' shadows: points on a textured ground and two blocks (the proxy: the exact
mesh), brightness from a known sun with exact shadows plus a sky term and multiplicative texture. The
search puts the sun within a degree or two of the truth; with the brightness shuffled (no shadows left
in it) its score collapses."""
import numpy as np
import pytest

from sunlit.errors import ParameterError
from sunlit.geometry.raycast import MeshRaycaster
from sunlit.lighting.sun.multiview import sun_from_shadows

UP = np.array([0.0, 0.0, 1.0])


def box(lo, hi):
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    V = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], float)
    F = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                  [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    return V, F


def scene(sun, n=30000, seed=0):
    rng = np.random.default_rng(seed)
    parts = [(np.array([[-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0.0]]), np.array([[0, 1, 2], [0, 2, 3]]))]
    parts += [box((-0.4, -0.4, 0), (0.4, 0.4, 1.2)), box((1.0, 0.8, 0), (1.3, 2.2, 0.7))]
    V = np.concatenate([p[0] for p in parts])
    offs = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
    F = np.concatenate([p[1] + o for p, o in zip(parts, offs)])
    # points: the ground outside the blocks and the blocks' tops and sides facing +x, -y
    P = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), np.zeros(n)])
    inside = ((np.abs(P[:, 0]) < 0.4) & (np.abs(P[:, 1]) < 0.4)) | \
        ((P[:, 0] > 1.0) & (P[:, 0] < 1.3) & (P[:, 1] > 0.8) & (P[:, 1] < 2.2))
    P = P[~inside]
    N = np.tile(UP, (len(P), 1))
    m = 3000
    side = np.column_stack([np.full(m, 0.4), rng.uniform(-0.4, 0.4, m), rng.uniform(0, 1.2, m)])
    top = np.column_stack([rng.uniform(-0.4, 0.4, m), rng.uniform(-0.4, 0.4, m), np.full(m, 1.2)])
    P = np.concatenate([P, side, top])
    N = np.concatenate([N, np.tile([1.0, 0, 0], (m, 1)), np.tile(UP, (m, 1))])
    rc = MeshRaycaster(V, F)
    t, _, _ = rc.cast(P + 1e-4 * N, np.broadcast_to(sun, P.shape))
    lit = ~np.isfinite(t)
    albedo = np.exp(rng.normal(0, 0.35, len(P)))[:, None] * np.array([0.5, 0.45, 0.4])
    I = albedo * (3.0 * np.clip(N @ sun, 0, None)[:, None] * lit[:, None] / np.pi + 0.15)
    return P, N, I, V, F


@pytest.mark.parametrize("elev, azim", [(35.0, -50.0), (58.0, 120.0)])
def test_the_sun_is_where_the_shadows_say(elev, azim):
    e, a = np.radians(elev), np.radians(azim)
    sun = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    P, N, I, V, F = scene(sun)
    est = sun_from_shadows(P, N, I, V, F, UP)
    assert np.degrees(np.arccos(np.clip(est.direction @ sun, -1, 1))) < 2.0
    assert abs(est.step - np.log(1 + 3.0 * np.sin(e) / np.pi / 0.15)) < 0.2      # the ground sun/sky step
    shuffled = sun_from_shadows(P, N, I[np.random.default_rng(1).permutation(len(I))], V, F, UP)
    assert shuffled.score < 0.1 * est.score


def test_too_few_points_are_refused():
    P, N, I, V, F = scene(np.array([0.5, 0.0, 0.866]), n=100)
    with pytest.raises(ParameterError, match="--sun-dir"):
        sun_from_shadows(P[:150], N[:150], I[:150], V, F, UP)


def test_any_hit_query_is_the_nearest_hits_finiteness():
    """`MeshRaycaster.occluded` (Embree's any-hit query) says a ray hits exactly where `cast` finds a hit."""
    _, _, _, V, F = scene(np.array([0.5, 0.0, 0.866]), n=10)
    rng = np.random.default_rng(4)
    O = rng.uniform([-3, -3, 0.01], [3, 3, 1.5], (20000, 3))
    D = rng.normal(size=(20000, 3))
    rc = MeshRaycaster(V, F)
    hit = rc.occluded(O, D)
    assert np.array_equal(hit, np.isfinite(rc.cast(O, D)[0]))
    assert 0.2 < hit.mean() < 0.8


def test_batched_scores_are_one_candidate_at_a_time():
    """The batched labels and the shared regressions give each candidate's (z, beta) as scoring it alone."""
    from scipy.spatial import cKDTree

    import sunlit.lighting.sun.multiview as sm
    from sunlit.geometry.directions import hemisphere_directions
    from sunlit.geometry.pointcloud import orientation_groups
    sun = np.array([0.45, -0.5, 0.74])
    P, N, I, V, F = scene(sun / np.linalg.norm(sun), n=4000)
    g = orientation_groups(N)
    y = np.log(I @ [0.2126, 0.7152, 0.0722])
    y -= np.array([y[g == m].mean() if (g == m).any() else 0.0 for m in range(3)])[g]     # centred per group
    nb = cKDTree(P).query(P, k=7)[1][:, 1:]
    rc = MeshRaycaster(V, F)
    O = P + 1e-3 * N
    dirs = np.concatenate([hemisphere_directions(UP, 40, max_zenith_deg=80.0), np.repeat(sun[None], 3, 0)])
    z, beta = sm._scores(rc, O, N, y, g, nb, dirs, batch=16)
    for i in list(range(0, len(dirs), 7)) + [len(dirs) - 1]:
        lit = (N @ dirs[i] > 0.1) & ~np.isfinite(rc.cast(O, np.broadcast_to(dirs[i], O.shape))[0])
        x = ((lit[nb].sum(axis=1) + lit) / 7 > 0.5).astype(float)
        x -= np.array([x[g == m].mean() if (g == m).any() else 0.0 for m in range(3)])[g]
        if x @ x < 10:
            assert z[i] == -np.inf
            continue
        b = x @ y / (x @ x)
        r = y - b * x
        assert beta[i] == pytest.approx(b, rel=1e-9)
        assert z[i] == pytest.approx(b / np.sqrt(r @ r / (len(y) - 4) / (x @ x)), rel=1e-9)
    assert np.all(z[-3:] == z[-1]) and np.isfinite(z).sum() > 30
