"""Eq. 14 (outdoor paper §2.3.1): exact recovery on synthetic samples, and
the daylight colour constraints holding when the data would break them."""
import numpy as np
import pytest

from sunlit.errors import ParameterError
from sunlit.lighting.outdoor_solve import solve_diffuse


def _samples(sun, sky, rho, n=3000, seed=0):
    rng = np.random.default_rng(seed)
    k = rng.integers(0, len(rho), n)
    P_sun = rng.uniform(0, 1, n) * (rng.uniform(size=n) > 0.4)      # shadowed samples have 0
    P_sky = rng.uniform(0.3, 1.0, n)
    E_obj = rng.uniform(0.0, 0.2, (n, 3))
    I = np.asarray(rho)[k] * (P_sun[:, None] * sun + P_sky[:, None] * sky + E_obj)
    return I, P_sun, P_sky, E_obj, k


def test_exact_recovery():
    sun, sky = np.array([9.0, 8.5, 7.6]), np.array([0.8, 1.0, 1.3])
    rho = np.array([[0.5, 0.4, 0.3], [0.2, 0.25, 0.3], [0.7, 0.7, 0.65]])
    res = solve_diffuse(*_samples(sun, sky, rho))
    assert res.sun == pytest.approx(sun, rel=1e-6)
    assert res.sky == pytest.approx(sky, rel=1e-6)
    assert res.albedo == pytest.approx(rho, rel=1e-6)
    assert res.rms < 1e-6


def test_colour_order_is_enforced():
    # data from a blue sun and a red sky: the constrained answer keeps daylight's order
    sun, sky = np.array([7.0, 8.0, 9.0]), np.array([1.3, 1.0, 0.8])
    rho = np.array([[0.5, 0.4, 0.3], [0.2, 0.25, 0.3]])
    res = solve_diffuse(*_samples(sun, sky, rho))
    assert res.sun[0] >= res.sun[1] - 1e-9 >= res.sun[2] - 2e-9
    assert res.sky[0] <= res.sky[1] + 1e-9 <= res.sky[2] + 2e-9
    assert res.rms > 1e-3                    # the unconstrained truth is not reachable


def test_min_inverse_albedo_bound():
    sun, sky = np.array([9.0, 8.5, 7.6]), np.array([0.8, 1.0, 1.3])
    rho = np.array([[0.5, 0.4, 0.3]])
    res = solve_diffuse(*_samples(sun, sky, rho), min_inv_rho=5.0)
    assert np.all(res.albedo <= 0.2 + 1e-9)


def test_no_samples_is_an_error():
    with pytest.raises(ParameterError, match="strokes"):
        solve_diffuse(np.zeros((0, 3)), [], [], np.zeros((0, 3)), [])
