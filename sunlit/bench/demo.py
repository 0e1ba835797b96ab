"""``sunlit demo``: a sunlit scene sunlit renders itself, an object inserted.

Everything comes from the package: the courtyard is rendered with Cycles
(:func:`sunlit.bench.synthetic.demo_scene`), the mesh is the bundled
Stanford bunny (:func:`sunlit.data.bundled_mesh`).
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from sunlit.data import bundled_mesh
from sunlit.io.images import write_image

log = logging.getLogger(__name__)

#: What ``sunlit demo`` writes into its folder.
DEMO_OUTPUTS = frozenset({"scene", "composite.png", "composite.mask.png", "composite.json", "ground_truth.png",
                          "comparison.png"})


def run_demo(out_dir, size=320, samples=32, ground_truth=True, progress: bool = False) -> dict:
    """``sunlit demo``: the courtyard rendered into ``out_dir``, the bunny inserted (``progress``: a samples
    bar while path tracing), beside the ground truth unless ``ground_truth`` is False. Returns a summary."""
    from sunlit.bench.metrics import masked_mse, masked_ssim
    from sunlit.bench.synthetic import demo_scene, insertion_pixel, render_insertion_ground_truth, render_scene_folder
    from sunlit.io.outputs import check_output_folder
    from sunlit.io.scene_folder import write_scene_folder
    from sunlit.options import InsertRequest, PlacementOptions, RenderOptions
    from sunlit.pipelines import projective
    from sunlit.scene import Material
    out = Path(out_dir)
    # an earlier demo's folder (nothing else in it) is the demo's own: it is written again, so the set-up
    # command can be run twice; any other non-empty folder is refused
    own = out.is_dir() and {p.name for p in out.iterdir()} <= DEMO_OUTPUTS
    out = check_output_folder(out, resume=own)
    if own and (out / "scene").is_dir():
        import shutil
        shutil.rmtree(out / "scene")
    out.mkdir(parents=True, exist_ok=True)
    # the set-up command: pymatting's one-time compilation here (announced), not in the first bare photo
    from sunlit.compiled import import_pymatting
    import_pymatting()
    spec = demo_scene(size, size * 3 // 4, samples)
    log.info("rendering the example scene (%dx%d, %d samples)...", spec.width, spec.height, samples)
    scene_dir = write_scene_folder(out / "scene", render_scene_folder(spec))
    pixel = insertion_pixel(spec)
    material = Material(base_color=(0.75, 0.75, 0.75), roughness=0.4)
    height = 0.45
    log.info("inserting the bunny at pixel %s,%s...", pixel[0], pixel[1])
    req = InsertRequest(PlacementOptions(mesh=bundled_mesh(), at=pixel, height=height, material=material),
                        output=out / "composite.png", scene_dir=scene_dir,
                        render=RenderOptions(samples=max(samples, 16), progress=progress))
    record = projective.insert(req)
    summary = {"scene": str(scene_dir), "composite": str(out / "composite.png"),
               "pixel": list(pixel), "timings": record["timings"]}
    if ground_truth:
        log.info("rendering the ground truth (the bunny really in the scene)...")
        gt, mask, _ = render_insertion_ground_truth(spec, bundled_mesh(), height, pixel,
                                                    material=material, samples=max(samples, 16))
        write_image(out / "ground_truth.png", gt)
        from sunlit.io.images import read_image
        comp = read_image(out / "composite.png")
        photo = read_image(scene_dir / "image.png")
        write_image(out / "comparison.png", np.concatenate([photo, comp, gt], axis=1))
        summary.update(ground_truth=str(out / "ground_truth.png"),
                       comparison=str(out / "comparison.png"),
                       object_ssim=round(masked_ssim(comp, gt, mask), 4),
                       object_mse=round(masked_mse(comp, gt, mask), 5))
    return summary
