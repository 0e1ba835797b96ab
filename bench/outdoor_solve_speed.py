"""Benchmark: the outdoor paper's diffuse illumination solve (Eq. 14,
``sunlit.lighting.outdoor_solve.solve_diffuse``) on 340 x 340 synthetic
samples with three material strokes (the paper's Table 2 size; it reports
3.0 s on a 2009 desktop). Prints the median of --repeats runs and checks the
answer against the truth the samples were made from.

    .venv/bin/python bench/outdoor_solve_speed.py [--size 340] [--repeats 7]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from sunlit.lighting.outdoor_solve import solve_diffuse


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=340)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    n = args.size * args.size
    sun, sky = np.array([9.0, 8.5, 7.6]), np.array([0.8, 1.0, 1.3])
    rho = np.array([[0.5, 0.4, 0.3], [0.2, 0.25, 0.3], [0.7, 0.7, 0.65]])
    k = rng.integers(0, 3, n)
    P_sun = rng.uniform(0, 1, n) * (rng.uniform(size=n) > 0.4)
    P_sky = rng.uniform(0.3, 1.0, n)
    E_obj = rng.uniform(0.0, 0.2, (n, 3))
    I = rho[k] * (P_sun[:, None] * sun + P_sky[:, None] * sky + E_obj)
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        res = solve_diffuse(I, P_sun, P_sky, E_obj, k)
        times.append(time.perf_counter() - t0)
    err = max(np.abs(res.sun / sun - 1).max(), np.abs(res.sky / sky - 1).max())
    print(f"{args.size} x {args.size} samples, 3 strokes: median {np.median(times):.3f} s "
          f"(min {min(times):.3f}); max relative error of sun/sky {err:.1e}")


if __name__ == "__main__":
    main()
