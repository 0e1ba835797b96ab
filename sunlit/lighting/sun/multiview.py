"""The sun's direction from the views' shadows and the proxy (multi-view paper: the sun is calibrated
from the probe; this estimates it from the photos when it is not given).

The paper's own cue, turned around: under the right sun, the proxy's shadow rays (§5's ``v_sun^init``)
put the points the photos show bright in the sun and the dark ones in shadow. Each candidate sun ``l``
labels the points lit (facing it, ``n . l > 0.1``, and its shadow ray missing the proxy), the labels
smoothed by a majority over each point's k nearest neighbours (the proxy's noise speckles single
points); then ``log Y = a_g + beta lit + noise`` with one intercept per orientation group (ground,
main wall, the rest: :func:`sunlit.geometry.pointcloud.orientation_groups`, so that the cosine
and the materials of different surfaces do not count as shadow), and the score is ``beta``'s
z-statistic: the sun-to-sky step over its standard error. Texture is independent of the shadows and
averages out; a wrong sun puts bright and dark points on both sides. Candidates: a Fibonacci cap of
the sky (~1500, every ~3 degrees, elevations 5-85), then a finer one (0.3 degrees) around the best.
Each candidate's shadow rays go in batches through an any-hit query, candidates whose labels agree are
scored once (issue 29 item 5: the same scores, ~0.6x the CPU seconds; scoring the cap on a quarter of the
points and rescoring its best on all moved the sun of a benchmark case: docs/benchmarks.md).
Our choice where the paper leaves it (it calibrates the sun with the probe): a grid search, because
the score is piecewise constant in ``l`` (a shadow edge jumps from point to point), on up to
``max_points`` points. Measured in docs/benchmarks.md; the pair-wise alternative (the brightness step
across neighbouring points the labels split) was tried first and failed (far off on case_000: the
labels' speckle outnumbers the true boundary's pairs; docs/history.md, "Multi-view rich intrinsics")."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sunlit.errors import ParameterError


@dataclass
class SunFromShadows:
    direction: np.ndarray      # (3,) world, towards the sun
    score: float               # z-statistic of the best candidate's sun-to-shadow step
    runner_up_deg: float       # angle to the best candidate at least 15 degrees away from it
    runner_up_score: float
    points: int                # points scored
    step: float                # the best candidate's beta: log-luminance step from shadow to sun


def _labels(rc, origins, normals, dirs, neighbours):
    """(B, n) bool: the points each direction of ``dirs`` (B, 3) lights (facing it, ``n . l > 0.1``, and its
    shadow ray missing the proxy), smoothed by a majority over each point and its k neighbours. The
    batch's shadow rays in one any-hit query."""
    facing = np.stack([normals @ l > 0.1 for l in dirs])       # per direction, as it alone would be
    b, i = np.nonzero(facing)
    lit = facing.copy()
    lit[b, i] = ~rc.occluded(origins[i], dirs[b])
    count = lit.astype(np.int16)
    for j in range(neighbours.shape[1]):
        count += lit[:, neighbours[:, j]]
    return 2 * count > neighbours.shape[1] + 1               # (sum + own) / (k + 1) > 0.5


def _z(x, yc, members):
    """(z, beta) of one candidate's labels ``x`` (float, centred here per group; z -inf with too few lit)."""
    for m in members:
        if len(m):
            x[m] -= x[m].mean()
    sxx = float(x @ x)
    if sxx < 10:
        return -np.inf, 0.0
    b = float(x @ yc) / sxx
    r = yc - b * x
    se = np.sqrt(float(r @ r) / max(len(yc) - 4, 1) / sxx)
    return b / max(se, 1e-12), b


def _scores(rc, origins, normals, yc, group, neighbours, dirs, batch: int = 32):
    """(z, beta) of each candidate direction; ``yc``: log luminance centred per group. Candidates whose
    labels are the same (near ones often are) share one regression."""
    z, beta = np.full(len(dirs), -np.inf), np.zeros(len(dirs))
    members = [np.nonzero(group == g)[0] for g in range(3)]
    done = {}
    for s in range(0, len(dirs), batch):
        for j, x in enumerate(_labels(rc, origins, normals, dirs[s:s + batch], neighbours), s):
            key = np.packbits(x).tobytes()
            if key not in done:
                done[key] = _z(x.astype(np.float64), yc, members)
            z[j], beta[j] = done[key]
    return z, beta


def sun_from_shadows(points, normals, I, vertices, faces, up, max_points: int = 20000, k: int = 6, seed: int = 0,
                     offset: float | None = None) -> SunFromShadows:
    """The sun direction (world) whose proxy shadows best split the points into bright and dark."""
    from scipy.spatial import cKDTree

    from sunlit.geometry.directions import hemisphere_directions
    from sunlit.geometry.pointcloud import orientation_groups
    from sunlit.geometry.raycast import MeshRaycaster
    P, N = np.asarray(points, np.float64), np.asarray(normals, np.float64)
    if len(P) < 200:
        raise ParameterError(f"{len(P)} points with normals are too few to find the sun from the shadows: "
                             "give --sun-dir X,Y,Z")
    up = np.asarray(up, np.float64) / np.linalg.norm(up)
    rng = np.random.default_rng(seed)
    sel = np.sort(rng.choice(len(P), min(len(P), max_points), replace=False))
    Ps, Ns = P[sel], N[sel]
    y = np.log(np.maximum(np.asarray(I, np.float64)[sel] @ np.array([0.2126, 0.7152, 0.0722]), 1e-5))
    group = orientation_groups(Ns)
    for g in range(3):
        if (group == g).any():
            y[group == g] -= y[group == g].mean()
    dist, nb = cKDTree(Ps).query(Ps, k=k + 1)
    rc = MeshRaycaster(vertices, faces)
    Q, _ = rc.closest(Ps)                                  # start on the proxy, as §5's rays do
    Q = np.where((np.linalg.norm(Q - Ps, axis=1) <= 5 * np.median(dist[:, 1]))[:, None], Q, Ps)
    eps = offset if offset is not None else 1e-3 * float(np.ptp(P, axis=0).max())
    O = Q + eps * Ns
    coarse = hemisphere_directions(up, 1600, max_zenith_deg=85.0)
    coarse = coarse[coarse @ up > np.sin(np.radians(5.0))]
    s, _ = _scores(rc, O, Ns, y, group, nb[:, 1:], coarse)
    if not np.isfinite(s).any():
        raise ParameterError("no sun direction casts a shadow across the reconstructed points: give "
                             "--sun-dir X,Y,Z")
    best = coarse[int(np.argmax(s))]
    fine = hemisphere_directions(best, 400, cone=(best, 4.0), max_zenith_deg=180.0)
    fine = fine[fine @ up > np.sin(np.radians(2.0))]
    sf, beta = _scores(rc, O, Ns, y, group, nb[:, 1:], fine)
    i = int(np.argmax(sf))
    d = fine[i] / np.linalg.norm(fine[i])
    far = coarse @ d < np.cos(np.radians(15.0))
    j = int(np.argmax(np.where(far, s, -np.inf)))
    return SunFromShadows(d, float(sf[i]), float(np.degrees(np.arccos(np.clip(coarse[j] @ d, -1, 1)))),
                          float(s[j]), len(sel), float(beta[i]))


__all__ = ["SunFromShadows", "sun_from_shadows"]
