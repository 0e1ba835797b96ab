"""§7's solve size in the multi-view layers, scored against the truth.

Issue 29 item 5: the e2e test's ray-cast capture
(tests/pipelines/test_rich_intrinsics.py) rendered at 4x its size (1280 x 960), decomposed once, then
v4's layers with the sparse solves at several sizes (``layers_for_view(max_solve_pixels=...)``, the
rest carried back by ``guided_upsample``), scored against the true albedo: the shadow-removal score
(|log| of the floor's shadow / sun reflectance ratio over the truth's, over the photo's; 0 is perfect)
and the scale-free RMS of log reflectance. Fills docs/benchmarks.md, "Multi-view rich intrinsics at
3.2 MP":

    PYTHONPATH=$PWD .venv/bin/python experiments/multiview_solve_size.py WORKDIR [SCALE, 4]
"""
import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'tests'))


def main(argv=None):
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("workdir", type=Path, help="where the capture is written")
    ap.add_argument("scale", type=int, nargs="?", default=4, help="the e2e test's 320 x 240 times this")
    a = ap.parse_args(argv)
    spec = importlib.util.spec_from_file_location('tri', ROOT / 'tests' / 'pipelines' / 'test_rich_intrinsics.py')
    tri = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tri)
    from conftest import _noise_texture

    import sunlit.pipelines.rich_intrinsics as ri
    from sunlit.io.images import read_image, write_exr, write_image
    from sunlit.lighting.envmap.equirect import equirect_directions, rotate_envmap
    from sunlit.options import IntrinsicsRequest
    s = a.scale
    tri.W, tri.H, tri.F = 320 * s, 240 * s, 260.0 * s
    tri.K = np.array([[tri.F, 0, tri.W / 2], [0, tri.F, tri.H / 2], [0, 0, 1.0]])
    d = a.workdir
    (d / 'photos').mkdir(parents=True, exist_ok=True)
    texs = [_noise_texture(0, n=1024, lo=0.15, hi=0.85), _noise_texture(1, n=1024, lo=0.15, hi=0.85)]
    truth = {}
    for i, ang in enumerate(np.radians(np.linspace(-125, -55, 8))):
        M = tri.look_at(np.array([4.2 * np.cos(ang), 4.2 * np.sin(ang) + 0.5, 1.6]))
        img, albedo, floor_lit, which = tri.render(M, texs)
        write_image(d / 'photos' / f'v{i}.png', np.clip(img, 0, 1))
        truth[f'v{i}.png'] = (M, albedo, floor_lit, which, img)
    env_w = np.where((equirect_directions(64, 32) @ [0, 0, 1.0] > 0)[..., None], tri.AMB, 0.0).astype(np.float32)
    R0 = truth['v0.png'][0][:3, :3]
    write_exr(d / 'probe.exr', rotate_envmap(env_w, R0))
    req = IntrinsicsRequest(photos=d / 'photos', output=Path('/nonexistent'), envmap=d / 'probe.exr',
                            sun_dir=tuple(R0 @ tri.SUN), sun_irradiance=(tri.E,), views=('v4.png',), max_size=640,
                            rays=32, progress=False)
    captured = {}
    orig = ri.layers_for_view

    def grab(*a, **k):
        captured['args'] = a
        return orig(*a, max_solve_pixels=125_000)           # the run's own layers: not scored
    ri.layers_for_view = grab
    try:
        ri.run_method(req, read_image(d / 'probe.exr'))
    finally:
        ri.layers_for_view = orig
    M, albedo, floor_lit, which, img = truth['v4.png']
    floor, geo = which == 0, which >= 0
    shadow = floor & ~floor_lit
    photo_ratio = img[shadow].mean() / img[floor_lit].mean()
    true_ratio = albedo[shadow].mean() / albedo[floor_lit].mean()
    for m in (1_300_000, 500_000, 300_000, 250_000, 125_000):
        t = time.process_time()
        R = orig(*captured['args'], max_solve_pixels=m)[0]['reflectance']
        est = R[shadow].mean() / R[floor_lit].mean()
        dl = np.log(np.maximum(R[geo], 1e-4)) - np.log(albedo[geo])
        dl -= dl.mean(axis=0)
        score = abs(np.log(est / true_ratio)) / abs(np.log(photo_ratio / true_ratio))
        print(f'{m} pixels: cpu {time.process_time() - t:.1f} s, shadow score {score:.3f}, '
              f'log-reflectance rms (scale-free) {np.sqrt((dl ** 2).mean()):.4f}', flush=True)


if __name__ == '__main__':
    main()
