"""The camera response and textured ground (issue 27 items 4-5): an 8-bit development set, the real set by ground.

Two subcommands, neither renders:

``make-8bit OUT DEV [DEV ...]``: each development case's linear render read as a camera's 8-bit photo:
auto-exposed (its 99th percentile to 1.05, so the brightest ~1% or, on a bright sunlit ground, far more
clips), clipped at 1, a 1/2.2 power curve (not sRGB's), 8-bit PNG; ``case.json``, ``gt/`` and the true
``scene/lighting.json`` copied, so ``experiments/confidence_fit.py OUT/DEV_NAME ...`` scores the
photo-only sun on it.

``ground RESULTS.json [RESULTS.json ...]``: the shadow direction on the ground (median, share within 20
degrees) of ``sunlit bench run --kind real`` results side by side, all sunlit photos and by ground
(the ``textured-ground`` tag or not), indoors and outdoors; then per photo.

    .venv/bin/python experiments/response_eval.py make-8bit /tmp/dev8 bench_out/dev_out256 bench_out/dev_wild256
    .venv/bin/python experiments/confidence_fit.py /tmp/dev8/dev_out256 /tmp/dev8/dev_wild256 --json rows.json
    .venv/bin/python experiments/response_eval.py ground BEFORE/results.json AFTER/results.json

Fills docs/benchmarks.md, section "Camera response and textured ground (issue 27 items 4-5; 2026-12-24)".
"""
from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np


def make_8bit(out: Path, devs: list) -> None:
    import cv2

    from sunlit.io.images import read_image
    for src in map(Path, devs):
        for case in sorted(src.glob("case_*")):
            dst = out / src.name / case.name
            (dst / "scene").mkdir(parents=True, exist_ok=True)
            shutil.copy(case / "case.json", dst / "case.json")
            shutil.copy(case / "scene" / "lighting.json", dst / "scene" / "lighting.json")   # the truth
            shutil.copytree(case / "gt", dst / "gt", dirs_exist_ok=True)
            photo = next(p for p in (case / "scene" / "image.exr", case / "scene" / "image.png") if p.exists())
            img = np.asarray(read_image(photo), np.float32)[..., :3]
            k = 1.05 / max(float(np.percentile(img, 99)), 1e-6)
            enc = np.clip(k * img, 0, 1) ** (1 / 2.2)
            cv2.imwrite(str(dst / "scene" / "image.png"), np.round(enc * 255).astype(np.uint8)[..., ::-1])
            print(f"{dst}: {float((enc >= 250 / 255).any(axis=2).mean()):.1%} of the pixels clipped")


def _stat(run: dict, names: list) -> str:
    e = np.array([run[n]["shadow_error_deg"] for n in names if run[n].get("shadow_error_deg") is not None])
    return "-" if e.size == 0 else f"{np.median(e):.1f}°, {np.mean(e <= 20):.0%} (n = {e.size})"


def ground_table(paths: list) -> None:
    runs = [{r["photo"]: r for r in json.loads(Path(p).read_text())["photos"]} for p in paths]
    names = [n for n, r in runs[0].items() if r["sun"]]
    first = runs[0]
    groups = {"all sunlit": names,
              "textured ground": [n for n in names if "textured-ground" in first[n]["tags"]],
              "not textured": [n for n in names if "textured-ground" not in first[n]["tags"]],
              "indoors": [n for n in names if first[n]["scene"] == "indoor"],
              "outdoors": [n for n in names if first[n]["scene"] == "outdoor"]}
    print("| shadow direction on the ground: median, within 20° | " + " | ".join(paths) + " |")
    print("|---" * (len(paths) + 1) + "|")
    for g, sel in groups.items():
        print(f"| {g} | " + " | ".join(_stat(r, sel) for r in runs) + " |")
    print()
    for n in names:
        cells = ["-" if r[n].get("shadow_error_deg") is None else f"{r[n]['shadow_error_deg']:.1f}" for r in runs]
        print(f"| {n} | " + " | ".join(cells) + " |")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    m = sub.add_parser("make-8bit", help="a development set as 8-bit camera photos")
    m.add_argument("out", type=Path)
    m.add_argument("dev", nargs="+")
    g = sub.add_parser("ground", help="the real set's shadow direction by ground type")
    g.add_argument("results", nargs="+")
    return p


def main(argv=None) -> None:
    args = build_parser().parse_args(argv)
    if args.command == "make-8bit":
        make_8bit(args.out, args.dev)
    else:
        ground_table(args.results)


if __name__ == "__main__":
    main()
