"""What `sunlit insert` costs beyond the path tracing itself.

Makes the demo courtyard at --size px (long side), then times, interleaved,
  (a) `sunlit insert` as a user runs it (a fresh process: wall time), and
  (b) a bare bpy render of the very same Cycles scene (the scene the pipeline
      builds, saved as a .blend; only `bpy.ops.render.render` is timed),
and reports medians, their ratio, and how many path-traced renders one
insertion made (from the OUT.json record and by counting render calls).

Fills docs/benchmarks.md, section "Insertion overhead: `sunlit insert` vs a bare `bpy` render
(2026-12-14)":

    .venv/bin/python experiments/insert_overhead.py --size 512 --samples 64 --repeats 3

Prints the result as JSON; ``--json FILE`` writes it too. The scene, the .blend and the outputs
go to ``--out DIR`` (kept, the scene reused when run again) or a temporary folder.
"""
from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import harness

BARE = r"""
import sys, time, bpy
bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
sc = bpy.context.scene
sc.render.filepath = sys.argv[2]
t = time.perf_counter()
bpy.ops.render.render(write_still=True)
print("BARE_RENDER_S", time.perf_counter() - t)
"""


def build_parser():
    ap = harness.parser(__doc__, repeats=3, json=True, out="folder to keep the scene in (default: a temporary one)",
                        out_aliases=("--work",))
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--samples", type=int, default=64)
    return ap


def main(argv=None):
    args = build_parser().parse_args(argv)
    work = args.out or Path(tempfile.mkdtemp(prefix="sunlit-bench-"))
    work.mkdir(parents=True, exist_ok=True)

    from sunlit.bench.synthetic import demo_scene, insertion_pixel, render_scene_folder
    from sunlit.data import bundled_mesh
    from sunlit.io.scene_folder import write_scene_folder
    from sunlit.options import InsertRequest, PlacementOptions, RenderOptions
    from sunlit.pipelines import projective
    from sunlit.render import save_open_scene
    from sunlit.render.cycles import scene as cycles_scene

    spec = demo_scene(args.size, args.size * 3 // 4, samples=args.samples)
    scene_dir = work / "scene"
    if not (scene_dir / "camera.json").exists():
        t = time.perf_counter()
        write_scene_folder(scene_dir, render_scene_folder(spec))
        print(f"scene rendered in {time.perf_counter() - t:.1f} s", file=sys.stderr)
    col, row = insertion_pixel(spec)
    cli = [str(Path(sys.executable).with_name("sunlit")), "insert", "--scene", str(scene_dir),
           "--object", str(bundled_mesh()), "--at", f"{col},{row}", "--height", "0.45",
           "--albedo", "0.75,0.75,0.75", "--roughness", "0.4", "--samples", str(args.samples),
           "-o", str(work / "out.png")]

    # The exact Cycles scene the pipeline renders, saved instead of rendered.
    blend = work / "insert_scene.blend"
    calls = []

    def save_instead(desc, progress=False):
        real = cycles_scene.render_passes

        def capture(sc, td, progress=False):
            calls.append(1)
            ims = sc.render.image_settings
            ims.media_type = "MULTI_LAYER_IMAGE"
            ims.color_depth = "32"
            save_open_scene(blend)
            return real(sc, td)
        cycles_scene.render_passes = capture
        try:
            return cycles_scene.render_scene(desc)
        finally:
            cycles_scene.render_passes = real

    projective.insert(InsertRequest(PlacementOptions(mesh=bundled_mesh(), at=(col, row), height=0.45),
                                    output=work / "capture.png", scene_dir=scene_dir,
                                    render=RenderOptions(samples=args.samples)), render=save_instead)

    cli_s, bare_s, bare_wall = [], [], []
    for i in range(args.repeats):
        t = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", BARE, str(blend), str(work / "bare.exr")],
                             capture_output=True, text=True, check=True).stdout
        bare_wall.append(time.perf_counter() - t)
        bare_s.append(float(next(l for l in out.splitlines() if l.startswith("BARE_RENDER_S")).split()[1]))
        t = time.perf_counter()
        subprocess.run(cli, check=True, capture_output=True)
        cli_s.append(time.perf_counter() - t)
        print(f"run {i + 1}: insert {cli_s[-1]:.2f} s, bare render {bare_s[-1]:.2f} s", file=sys.stderr)
    record = json.loads((work / "out.json").read_text())
    result = {
        "size": [spec.width, spec.height], "samples": args.samples, "repeats": args.repeats,
        "insert_wall_s_median": statistics.median(cli_s),
        "bare_render_s_median": statistics.median(bare_s),
        "bare_process_wall_s_median": statistics.median(bare_wall),
        "ratio_insert_over_bare_render": statistics.median(cli_s) / statistics.median(bare_s),
        "path_traced_renders_per_insertion": record["path_traced_renders"],
        "render_calls_counted": len(calls),
        "insert_stage_timings_last_run": record["timings"],
    }
    harness.report(args, "insert_overhead", result, json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
