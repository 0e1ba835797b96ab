"""The photo-only sun, one cue at a time (issue 27's ablation).

Two test sets, neither tuned on:

- a real-photo benchmark (``sunlit bench make DIR --kind real``), scored as ``bench run`` scores it
  (:func:`sunlit.bench.real.score_photo`: the shadow direction on the estimated ground against the
  hand-marked pairs, or against the true sun's on the true ground);
- a synthetic benchmark's ``bench run`` results of the projective method in ``geometry`` and
  ``image`` mode (the wide test profile), scored against the true sun in camera space.

For each sunlit photo or case, the estimate as the CLI makes it, then one cue at a time:

- ``true focal``: the same estimate with the true focal length given (``--K``; real photos whose
  focal is known exactly, i.e. the panorama crops) - the calibration's share of the error;
- ``true geometry``: (synthetic only) geometry mode against image mode - the layout's and the
  calibration's share together;
- ``best hypothesis``: the best of the estimate, its rivals and the hypotheses the physical checks
  rejected - is the right sun among what the estimators propose (then the ranking loses it), or not
  (then the estimators never saw it);
- ``turned about up``: the estimate turned 180 degrees about the ground's normal - how often the
  error is the front/back ambiguity (a window behind the camera, the edge-plane estimator's
  two-fold answer).

Everything is recomputed from the records: nothing is tuned here. Fills docs/benchmarks.md, section "Real
photos, the wide test profile and a confidence that is not high by mistake (issue 27)", its part "Where
the photo-only sun goes wrong, one cue at a time".

    python experiments/sun_ablation.py --real bench_out/real [--wide bench_out/wide_indoor384] --json ablation.json
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from sunlit.bench.real import load_annotations, score_photo, true_camera


def _unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


def turned(sun, up):
    """``sun`` turned 180 degrees about ``up`` (its elevation kept, its azimuth reversed)."""
    s, n = _unit(sun), _unit(up)
    return 2 * np.dot(s, n) * n - s


def candidates(record: dict) -> list:
    """The estimate, its rivals and the rejected hypotheses (directions)."""
    out = [record["sun_direction"]]
    for key in ("sun_rivals", "sun_rejected"):
        out += [r["direction"] for r in record.get(key) or [] if r.get("direction") is not None]
    return out


def family(source: str | None) -> str:
    s = (source or "none").split("(")[0].split(";")[0].strip()
    return s.replace("shading fit + shadow-edge plane", "shading + edge plane")


def _error(path, ph, record, sun=None) -> float | None:
    if sun is not None:
        record = {**record, "sun_direction": list(map(float, sun))}
    return score_photo(path, ph, record).get("shadow_error_deg")


def real_rows(root: Path) -> list:
    from sunlit.bench.real import run_sun
    from sunlit.options import PhotoOptions
    from sunlit.pipelines.sun import estimate_sun
    photos, _ = load_annotations(root / "photos")
    records = root / "results" / "real" / "records"
    rows = []
    for ph in photos:
        if not ph.sun:
            continue
        path = root / "photos" / ph.file
        rec_file = records / f"{ph.name}.json"
        rec = json.loads(rec_file.read_text()) if rec_file.exists() else run_sun(path, ph)[0]
        if rec is None:
            rows.append({"photo": ph.file, "scene": ph.scene, "refused": True})
            continue
        base = _error(path, ph, rec)
        if base is None:
            continue
        row = {"photo": ph.file, "scene": ph.scene, "family": family(rec.get("sun_direction_source")),
               "confidence": rec.get("sun_confidence"), "estimate": base}
        errs = [_error(path, ph, rec, c) for c in candidates(rec)]
        row["best_hypothesis"] = min(e for e in errs if e is not None)
        row["hypotheses"] = len(errs)
        up = rec["photo_only"]["calibration"].get("up") or rec["plane_normal"]
        row["turned_about_up"] = _error(path, ph, rec, turned(rec["sun_direction"], up))
        if true_camera(ph) is not None:
            w, h = ph.size
            opts = PhotoOptions(K=(ph.focal_px, ph.focal_px, w / 2, h / 2))
            method = "outdoor" if ph.scene == "outdoor" else "projective"
            try:
                rk = estimate_sun(path, None, at=ph.ground_point, method=method, photo=opts)
                row["true_focal"] = _error(path, ph, rk)
            except Exception as exc:            # a refusal with the true focal: said, not hidden
                row["true_focal_refused"] = str(exc).splitlines()[0]
        rows.append(row)
        print(ph.file, {k: (round(v, 1) if isinstance(v, float) else v) for k, v in row.items() if k != "photo"},
              file=sys.stderr)
    return rows


def _angle(a, b) -> float:
    return float(np.degrees(np.arccos(np.clip(np.dot(_unit(a), _unit(b)), -1, 1))))


def wide_rows(root: Path) -> list:
    rows = []
    for case in sorted(p for p in root.glob("case_*") if p.is_dir()):
        truth = json.loads((case / "scene" / "lighting.json").read_text())["sun_direction"]
        row = {"case": case.name}
        for mode in ("given", "geometry", "image"):
            f = root / "results" / f"projective-{mode}" / f"{case.name}.json"
            if not f.exists():
                continue
            rec = json.loads(f.read_text())
            if rec.get("sun_direction") is None:
                row[mode] = 180.0
                continue
            row[mode] = _angle(rec["sun_direction"], truth)
            if mode == "image":
                row["family"] = family(rec.get("sun_direction_source"))
                row["best_hypothesis"] = min(_angle(c, truth) for c in candidates(rec))
                row["hypotheses"] = len(candidates(rec))
                up = rec["photo_only"]["calibration"].get("up") or rec["plane_normal"]
                row["turned_about_up"] = _angle(turned(rec["sun_direction"], up), truth)
        rows.append(row)
    return rows


def sun_only_rows(root: Path, method: str) -> list:
    """``sunlit sun`` on each case's photo alone (image mode, no render) against the true sun."""
    import tempfile

    from sunlit.bench.run import discover_cases, mode_view
    from sunlit.pipelines.sun import estimate_sun
    rows = []
    for case in discover_cases(root)[0]:
        truth = json.loads((case.scene / "lighting.json").read_text())["sun_direction"]
        with tempfile.TemporaryDirectory() as td:
            view = mode_view(case.scene, "image", Path(td) / "scene")
            try:
                rec = estimate_sun(None, view, at=tuple(case.insert["pixel"]), method=method)
            except Exception as exc:              # a refusal counts as 180 degrees, said in the row
                rows.append({"case": case.name, "image": 180.0, "refused": str(exc).splitlines()[0]})
                continue
        up = rec["photo_only"]["calibration"].get("up") or rec["plane_normal"]
        rows.append({"case": case.name, "image": _angle(rec["sun_direction"], truth),
                     "family": family(rec.get("sun_direction_source")), "confidence": rec.get("sun_confidence"),
                     "best_hypothesis": min(_angle(c, truth) for c in candidates(rec)),
                     "turned_about_up": _angle(turned(rec["sun_direction"], up), truth)})
        print(case.name, rows[-1], file=sys.stderr)
    return rows


def _stats(values) -> dict | None:
    v = np.array([x for x in values if x is not None], np.float64)
    if v.size == 0:
        return None
    return {"n": int(v.size), "median": float(np.median(v)), "within_20": float(np.mean(v <= 20) * 100)}


def table(rows: list, columns: list) -> str:
    lines = ["| | n | median (deg) | within 20 deg |", "|---|---|---|---|"]
    for label, key in columns:
        s = _stats(r.get(key) for r in rows)
        if s:
            lines.append(f"| {label} | {s['n']} | {s['median']:.1f} | {s['within_20']:.0f}% |")
    fams = sorted({r.get("family") for r in rows if r.get("family")})
    lines += ["", "| estimator family | n | estimate median | best hypothesis median |", "|---|---|---|---|"]
    key = "estimate" if any("estimate" in r for r in rows) else "image"
    for f in fams:
        sel = [r for r in rows if r.get("family") == f]
        a, b = _stats(r.get(key) for r in sel), _stats(r.get("best_hypothesis") for r in sel)
        lines.append(f"| {f} | {a['n']} | {a['median']:.1f} | {b['median']:.1f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--real", type=Path, help="a real-photo benchmark after `sunlit bench run DIR --no-render`")
    ap.add_argument("--wide", type=Path, action="append", default=[],
                    help="a synthetic benchmark after `bench run --method projective --mode geometry|image`")
    ap.add_argument("--sun-only", type=Path, action="append", default=[],
                    help="a synthetic benchmark: `sunlit sun` on each photo alone, no render")
    ap.add_argument("--method", default="projective", choices=("projective", "outdoor"),
                    help="the --sun-only method")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    out = {}
    if a.real:
        rows = real_rows(a.real)
        out["real"] = rows
        print("## Real photos (shadow direction on the ground, deg)\n")
        print(table(rows, [("the estimate (photo alone)", "estimate"), ("the true focal given", "true_focal"),
                           ("the best of the hypotheses", "best_hypothesis"),
                           ("the estimate turned 180 deg about up", "turned_about_up")]))
        sub = [r for r in rows if "true_focal" in r]
        print(f"\nphotos with the true focal: estimate {(_stats(r['estimate'] for r in sub) or {}).get('median')}, "
              f"true focal {(_stats(r['true_focal'] for r in sub) or {}).get('median')}\n")
    for w in a.wide:
        rows = wide_rows(w)
        out[str(w)] = rows
        print(f"## {w} (sun against the true sun, deg)\n")
        print(table(rows, [("given mode", "given"), ("geometry mode (true geometry)", "geometry"),
                           ("image mode (photo alone)", "image"),
                           ("image mode, best of the hypotheses", "best_hypothesis"),
                           ("image mode turned 180 deg about up", "turned_about_up")]))
        print()
    for w in a.sun_only:
        rows = sun_only_rows(w, a.method)
        out[f"{w} sun only"] = rows
        print(f"## {w}, `sunlit sun` on the photo alone ({a.method}; deg against the true sun)\n")
        print(table(rows, [("image mode (photo alone)", "image"),
                           ("image mode, best of the hypotheses", "best_hypothesis"),
                           ("image mode turned 180 deg about up", "turned_about_up")]))
        print()
    if a.json:
        a.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
