"""Synthetic training data in scanned rooms (light-source paper §1, §4.3 and the generator it extends).

``sunlit dataset make --scans DIR --objects DIR -o dataset/``: for every scan
(one per sub-folder, docs/SPEC.md "A scan folder") the lights come from its
``lights.json`` (else ``sunlit lights`` runs on it; ``--lights fixed`` is the
paper's old fixed-light dataset). Per image, objects are dropped with Blender
rigid-body physics onto free floor and table regions in view of a frame,
rendered in Cycles with the scan as a shadow catcher (the real furniture hides
them and receives their shadows), the detected lights and the window's sky,
multiplied by the frame's exposure (§4.3: "the per-frame exposure is also used
during post processing of the rendered objects") and composited into the real
frame (differential compositing with the shadow-catcher ratio). The
annotations are BOP's (:mod:`sunlit.io.bop`) plus COCO.

:func:`make_dataset` is the driver; the steps it calls, in order:

1. :func:`sunlit.io.scan.find_scans`, :func:`sunlit.io.objects.read_object_library` — the inputs;
   :func:`recipe` — what identifies the dataset (``dataset.json``: a resumed run must match);
2. per scan, :func:`sunlit.synthesis.plan.plan_scan` — lights, up, support, drop points, poses,
   materials: one :class:`sunlit.synthesis.job.FrameJob` per image, kept in ``work/scan_*/plan.json``;
3. per job, :func:`sunlit.synthesis.frame.make_frame` — physics with rejection
   (:mod:`sunlit.synthesis.settle`), render, composite, masks, annotations, written atomically
   (a frame whose record exists is returned as is) — in a process pool or as Ray tasks;
4. :func:`sunlit.io.bop.gather` — the BOP files of every chunk from the frames' records.

``sunlit dataset check`` and ``show`` are :func:`sunlit.io.bop_check.check_dataset` and
:func:`sunlit.io.bop_sheet.draw_dataset`. The choices the paper leaves open are in the steps'
module docstrings (:mod:`sunlit.synthesis.plan`, :mod:`sunlit.synthesis.settle`,
:mod:`sunlit.synthesis.frame`).
"""
from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict
from pathlib import Path

from sunlit.errors import InputFileError, OutputFileError
from sunlit.io import bop
from sunlit.io.atomic import atomic_write_json
from sunlit.io.bop import gather
from sunlit.io.bop_check import check_dataset
from sunlit.io.bop_sheet import draw_dataset
from sunlit.io.files import read_json
from sunlit.io.run_record import file_sha256
from sunlit.io.scan import find_scans
from sunlit.options.dataset import DatasetOptions, parse_range
from sunlit.synthesis.frame import make_frame
from sunlit.synthesis.job import FrameJob
from sunlit.synthesis.plan import plan_scan

log = logging.getLogger(__name__)

DATASET_VERSION = 2          # 2: cam_K in BOP's pixel convention (cx, cy 0.5 below SPEC's), COCO by pycocotools




def _sha(path) -> str:
    return file_sha256(path)[:16]


def recipe(scans, models, opts: DatasetOptions) -> dict:
    """What identifies a dataset: its inputs (names and contents) and the options that decide
    its content (not ``threads``: a run resumed with other --jobs / --ray is the same dataset)."""
    options = {k: v for k, v in asdict(opts).items() if k != "threads"}
    return {"version": DATASET_VERSION, "options": options,
            "scans": [{"folder": str(s), "frames": _sha(s / "frames.json") if (s / "frames.json").exists() else None}
                      for s in scans],
            "objects": [{"file": m.path.name, "sha": _sha(m.path), "units_scale": m.scale} for m in models]}


def _check_out(out: Path, rec: dict) -> None:
    if out.exists() and not out.is_dir():
        raise OutputFileError(f"-o {out}: exists and is not a folder")
    meta = out / "dataset.json"
    if meta.exists():
        old = read_json(meta, "dataset recipe")
        if not isinstance(old, dict) or {k: v for k, v in old.items() if k != "run"} != json.loads(json.dumps(rec)):
            raise OutputFileError(f"-o {out}: holds a different dataset (other scans, objects or options); "
                                  "choose another -o or remove it")
    elif out.exists() and any(out.iterdir()):
        raise OutputFileError(f"-o {out}: is not empty and holds no dataset.json; choose an empty or new folder")


def _read_plan(plan_file: Path) -> list[FrameJob]:
    """A scan's plan written by an earlier run (``work/scan_*/plan.json``)."""
    plan = read_json(plan_file, "dataset plan")
    try:
        return [FrameJob.from_json(j) for j in plan]
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise InputFileError(f"{plan_file}: is not a plan an earlier `sunlit dataset make` wrote ({exc!r:.60}); "
                             "remove the work folder to plan again") from None


def _plan_all(out: Path, scans, models, opts: DatasetOptions, rec: dict, run: dict | None = None) -> list[FrameJob]:
    """Every scan's jobs (kept in ``work/scan_*/plan.json``: a resumed run replays them), the
    recipe, models and camera.json written. A refused plan (no floor, too many objects) leaves
    no folder behind when the run made it."""
    from sunlit.io.scan import read_scan
    fresh = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        # first: a run stopped while planning resumes; "run" is this (latest) run's record
        atomic_write_json(out / "dataset.json", {**rec, "run": run} if run is not None else rec)
        all_jobs, first_camera = [], None
        for s, folder in enumerate(scans):
            scan = read_scan(folder)
            work = out / "work" / f"scan_{s:06d}"
            work.mkdir(parents=True, exist_ok=True)
            plan_file = work / "plan.json"
            if plan_file.exists():
                jobs_s = _read_plan(plan_file)
            else:
                jobs_s = plan_scan(scan, s, models, opts, work, 0)
                atomic_write_json(plan_file, [j.to_json() for j in jobs_s])
            for j in jobs_s:
                j.root = str(out)
            all_jobs += jobs_s
            if first_camera is None:
                K, (W, H) = bop.bop_K(jobs_s[0].K), jobs_s[0].size        # BOP's convention, as cam_K
                first_camera = {"cx": K[0, 2], "cy": K[1, 2], "fx": K[0, 0], "fy": K[1, 1], "width": W, "height": H,
                                "depth_scale": bop.DEPTH_SCALE}
        bop.write_models(out, models)
        atomic_write_json(out / "camera.json", first_camera)
    except BaseException:
        if fresh:
            import shutil
            shutil.rmtree(out, ignore_errors=True)
        raise
    return all_jobs


def _run_frames(todo: list[FrameJob], threads: int, jobs: int, ray: str | None, progress: bool,
                started_ray: bool) -> list[dict]:
    """:func:`make_frame` for every job: as Ray tasks of ``threads`` CPUs, in ``jobs`` processes
    or here; the records as they come (Ray shut down after, if this run started it)."""
    from tqdm import tqdm
    bar = tqdm(total=len(todo), desc="dataset frames", unit="frame", disable=not progress)
    results = []
    if ray is not None:
        from sunlit.parallel import map_in_ray
        it = map_in_ray(make_frame, todo, num_cpus=threads)
    elif jobs > 1:
        from sunlit.parallel import map_in_processes
        it = map_in_processes(make_frame, todo, jobs, ordered=False)
    else:
        it = map(make_frame, todo)
    try:
        for r in it:
            results.append(r)
            bar.update(1)
    finally:
        bar.close()
        if started_ray:
            import ray as _ray
            _ray.shutdown()
    return results


def make_dataset(scans_dir, objects_dir, out, opts: DatasetOptions, jobs: int = 1, ray: str | None = None,
                 progress: bool = True, limit: int | None = None, run: dict | None = None) -> dict:
    """``sunlit dataset make`` (module docstring): plan, run the frames (skipping the done
    ones), gather the BOP files. Returns a summary; progress messages are logged. ``limit``: make
    at most that many frames. ``run``: the run's record (:func:`sunlit.io.run_record.run_record`),
    kept in dataset.json (the latest run's: it is not part of the recipe) and the summary."""
    from sunlit.io.objects import read_object_library
    from sunlit.io.outputs import check_output_folder
    out = Path(out)
    scans = find_scans(scans_dir)
    models = read_object_library(objects_dir, opts.units)
    rec = recipe(scans, models, opts)
    check_output_folder(out, "-o", input_folders=[scans_dir, objects_dir], resume=True)
    _check_out(out, rec)
    started_ray = False
    if ray is not None:
        from sunlit.parallel import ray_connect
        started_ray = ray_connect(ray, jobs * opts.threads)   # a bad address fails before anything is written
    all_jobs = _plan_all(out, scans, models, opts, rec, run)
    for stale in (out / "train_pbr").rglob("*.tmp-*"):       # a killed run's half-written files
        stale.unlink(missing_ok=True)
    todo = [j for j in all_jobs if not bop.frame_paths(out, j.chunk, j.im)["record"].exists()]
    if limit is not None:
        todo = todo[:limit]
    t0 = time.perf_counter()
    results = _run_frames(todo, opts.threads, jobs, ray, progress, started_ray)
    seconds = time.perf_counter() - t0
    summary = gather(out, bop.category_names([m.path for m in models]))
    summary.update({"frames_made": len(results), "frames_skipped": len(all_jobs) - len(todo),
                    "seconds": seconds, "frames_per_minute": 60 * len(results) / seconds if results else None,
                    "mode": "ray" if ray is not None else f"pool x{jobs}" if jobs > 1 else "serial"})
    if run is not None:
        summary["run"] = run
    return summary


# the steps the command line and older callers import from here
__all__ = ["DatasetOptions", "check_dataset", "draw_dataset", "find_scans", "gather", "make_dataset", "make_frame",
           "parse_range", "plan_scan", "recipe"]
