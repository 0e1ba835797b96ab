"""A light probe that shows the sun (issue 28, item 1): the sun found in given envmaps, taken out, and
what that does to given-mode insertion.

Fills docs/benchmarks.md, section "A probe that shows the sun (issue 28, 2026-12-24)":

    .venv/bin/python experiments/probe_sun_eval.py panoramas --hdri ../shared/data/hdri
    .venv/bin/python experiments/probe_sun_eval.py probes BENCH              # BENCH made with --probe-sun
    .venv/bin/python experiments/probe_sun_eval.py sunless BENCH BENCH_NOSUN # the same cases, sunless envmaps
    sunlit bench run BENCH --method projective --mode given --samples 16      # and on BENCH_NOSUN
    .venv/bin/python experiments/probe_sun_eval.py compare BENCH/results/projective-given \\
        BENCH_NOSUN/results/projective-given [OLD/results/projective-given]
    .venv/bin/python experiments/probe_sun_eval.py choices BENCH [BENCH ...] --hdri ../shared/data/hdri

- ``panoramas``: each HDR panorama's decision (sun / none / lamps), the removed sun's direction,
  elevation, irradiance (RGB and luminance), share of the map's light, pixels, clipped or not, the
  angle to the disk's centre computed independently (the luminance-weighted centroid of the pixels
  above half the peak), Eq. 2's irradiance on a surface facing the sun before and after, and seconds.
- ``probes``: on a ``bench make --probe-sun`` set without rendering: how much of each drawn disk the
  probe sees, the decision with the given (true) direction and without any, the removed sun's
  direction error, its irradiance over the drawn one, and ``S_env`` of the plane (Eq. 2) from the
  filled envmap over the sunless render's.
- ``sunless``: a copy of a ``--probe-sun`` set (links) whose envmaps are the renders without the disk
  (``gt/envmap_without_sun.exr``): the same cases without the sun in the probe.
- ``choices``: the halo's threshold (off, 8, 4, 2 times the sky around): on the sunny panoramas the
  light removed and what stays above the sky within 5 deg of the sun; on the probes that see the sun
  the plane's ``S_env`` from the filled map against the sunless render's.
- ``compare``: two or three ``bench run`` results (with the probe sun, without it, and optionally the
  code before the change on the probe-sun set), object and shadow SSIM per case and on average.

``--json FILE`` the rows; ``--out DIR`` probe_sun_eval.md / .json.
"""
from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import harness
import numpy as np


def _fmt(x, nd=3):
    return "—" if x is None or (isinstance(x, float) and not np.isfinite(x)) else f"{x:.{nd}f}"


def disk_centre(pano):
    """The sun disk's centre, independently: the luminance-weighted centroid on the sphere of the
    pixels above half the peak."""
    from sunlit.colour import LUMA
    from sunlit.lighting.envmap.equirect import equirect_directions
    lum = pano[..., :3] @ LUMA
    sel = lum >= 0.5 * lum.max()
    d = equirect_directions(pano.shape[1], pano.shape[0])[sel]
    c = (d * lum[sel, None]).sum(axis=0)
    return c / np.linalg.norm(c)


def panoramas(hdri: Path):
    from sunlit.colour import LUMA
    from sunlit.geometry.directions import angular_error_deg
    from sunlit.io.images import read_image
    from sunlit.lighting.envmap.equirect import direction_to_equirect
    from sunlit.lighting.envmap.irradiance import irradiance_from_envmap
    from sunlit.lighting.sources.sun_disk import without_sun
    rows = []
    for path in sorted(hdri.glob("*")):
        if path.suffix.lower() not in (".hdr", ".exr"):
            continue
        pano = read_image(path)[..., :3]
        t0 = time.perf_counter()
        out, disk, search = without_sun(pano)
        row = {"file": path.name, "size": [pano.shape[1], pano.shape[0]], "status": search.status,
               "seconds": time.perf_counter() - t0, "candidates": len(search.candidates),
               "unchanged": bool(disk is None and np.array_equal(out, pano)), "note": search.note}
        if disk is not None:
            u, v = direction_to_equirect(disk.direction, pano.shape[1], pano.shape[0])
            before, after = (float(irradiance_from_envmap(m, disk.direction[None], None)[0] @ LUMA)
                             for m in (pano, out))
            row.update({"direction": disk.direction.tolist(), "uv": [float(u), float(v)],
                        "elevation_deg": float(np.degrees(np.arcsin(-disk.direction[1]))),
                        "irradiance": disk.irradiance.tolist(), "illuminance": float(disk.irradiance @ LUMA),
                        "share": disk.share, "pixels": disk.pixels, "disk_pixels": disk.disk_pixels,
                        "solid_angle_sr": disk.solid_angle_sr, "clipped": disk.clipped,
                        "to_disk_centre_deg": angular_error_deg(disk.direction, disk_centre(pano)),
                        "E_facing_before": before, "E_facing_after": after})
        print(json.dumps(row), flush=True)
        rows.append(row)
    table = harness.markdown_table(
        ["panorama", "decision", "direction (u, v) px", "elevation", "to the disk's centre", "removed E (RGB)",
         "luminance", "share", "pixels (disk + halo)", "clipped", "E facing the sun before → after", "s"],
        [[r["file"], r["status"], f"({r['uv'][0]:.1f}, {r['uv'][1]:.1f})" if "uv" in r else "—",
          f"{r['elevation_deg']:.1f}°" if "uv" in r else "—",
          f"{r['to_disk_centre_deg']:.3f}°" if "uv" in r else "—",
          "(" + ", ".join(f"{x:.3g}" for x in r["irradiance"]) + ")" if "uv" in r else "—",
          _fmt(r.get("illuminance"), 3), _fmt(r.get("share"), 3),
          f"{r['disk_pixels']} + {r['pixels'] - r['disk_pixels']}" if "uv" in r else "—",
          str(r.get("clipped", "—")).lower(),
          f"{r['E_facing_before']:.3f} → {r['E_facing_after']:.3f}" if "uv" in r else "unchanged" if r["unchanged"]
          else "CHANGED", f"{r['seconds']:.2f}"] for r in rows])
    return rows, table


def probes(bench: Path, limit=None):
    from sunlit.colour import LUMA
    from sunlit.geometry.directions import angular_error_deg
    from sunlit.io.images import read_image
    from sunlit.lighting.envmap.irradiance import shading_from_envmap
    from sunlit.lighting.sources.sun_disk import find_sun_disk, without_sun
    rows = []
    for case in harness.case_dirs(bench, "case.json", limit):
        info = json.loads((case / "case.json").read_text())
        drawn = info.get("probe_sun")
        if drawn is None:
            continue
        env = read_image(case / "scene" / "envmap.exr")
        sunless = read_image(case / "gt" / "envmap_without_sun.exr")
        truth = np.asarray(json.loads((case / "scene" / "lighting.json").read_text())["sun_direction"])
        up = np.asarray(info["up_cam"])
        out, disk, search = without_sun(env, near=truth)
        blind = find_sun_disk(env)
        S = [float(shading_from_envmap(m, up[None])[0] @ LUMA) for m in (out, sunless, env)]
        row = {"case": case.name, "kind": info["kind"], "visible_fraction": drawn["visible_fraction"],
               "status": search.status, "blind_status": blind.status,
               "blind_is_the_sun": bool(blind.sun is not None
                                        and angular_error_deg(blind.sun.direction, truth) < 1.0),
               "S_env_filled_over_sunless": S[0] / S[1], "S_env_with_sun_over_sunless": S[2] / S[1]}
        if disk is not None:
            e_drawn = float(np.asarray(drawn["irradiance_rgb"]) @ LUMA)
            row.update({"error_deg": angular_error_deg(disk.direction, truth),
                        "irradiance_over_drawn": float(disk.irradiance @ LUMA) / e_drawn if e_drawn > 0 else None,
                        "pixels": disk.pixels})
        print(json.dumps(row), flush=True)
        rows.append(row)
    table = harness.markdown_table(
        ["case", "kind", "disk seen", "decision (true direction given)", "decision (none given)", "direction error",
         "removed E / drawn", "S_env filled / sunless", "S_env with the sun / sunless"],
        [[r["case"], r["kind"], f"{100 * r['visible_fraction']:.0f}%", r["status"],
          r["blind_status"] + (" (the sun)" if r["blind_is_the_sun"] else ""),
          f"{r['error_deg']:.2f}°" if "error_deg" in r else "—", _fmt(r.get("irradiance_over_drawn")),
          _fmt(r["S_env_filled_over_sunless"], 4), _fmt(r["S_env_with_sun_over_sunless"], 2)] for r in rows])
    seen = [r for r in rows if r["visible_fraction"] > 0]
    err = [r["error_deg"] for r in rows if "error_deg" in r]
    table += (f"\n\n{len(seen)} of {len(rows)} probes see some of the disk; removed in "
              f"{len(err)}; direction error median {_fmt(float(np.median(err)) if err else None, 2)}°, max "
              f"{_fmt(float(np.max(err)) if err else None, 2)}°; without a given direction the rules take the sun "
              f"in {sum(r['blind_is_the_sun'] for r in seen)} of {len(seen)}.")
    return rows, table


def sunless(bench: Path, out: Path):
    """``out``: the cases of ``bench`` (links) with ``scene/envmap.exr`` the render without the disk."""
    if out.exists():
        raise SystemExit(f"{out} exists")
    out.mkdir(parents=True)
    os.symlink((bench / "objects").resolve(), out / "objects")
    n = 0
    for case in harness.case_dirs(bench, "gt/envmap_without_sun.exr"):
        dst = out / case.name
        (dst / "scene").mkdir(parents=True)
        for f in (case / "scene").iterdir():
            src = case / "gt" / "envmap_without_sun.exr" if f.name == "envmap.exr" else f
            os.symlink(src.resolve(), dst / "scene" / f.name)
        os.symlink((case / "gt").resolve(), dst / "gt")
        shutil.copy(case / "case.json", dst / "case.json")
        n += 1
    rows = [{"cases": n, "folder": str(out)}]
    return rows, f"{n} cases linked into {out} with the sunless envmaps"


def compare(runs):
    data = [json.loads((Path(r) / "results.json").read_text()) for r in runs]
    by = [{c["case"]: c for c in d["cases"]} for d in data]
    names = sorted(set(by[0]) & set(by[1]))
    labels = ["probe sun", "sunless", "before the change"][:len(runs)]
    rows = []
    for n in names:
        row = {"case": n, "material": by[0][n]["material"]}
        for lab, b in zip(labels, by):
            if n in b:
                row[lab] = {"object_ssim": b[n]["object_ssim"], "shadow_ssim": b[n]["shadow_ssim"]}
        row["probe_sun"] = by[0][n].get("probe_sun")
        row["probe_sun_error_deg"] = by[0][n].get("probe_sun_error_deg")
        rows.append(row)

    def mean(lab, key):
        v = [r[lab][key] for r in rows if lab in r]
        return float(np.mean(v)) if v else float("nan")
    header = ["case", "material", "probe's sun"] + [f"{lab}: object / shadow SSIM" for lab in labels]
    body = [[r["case"], r["material"], (r["probe_sun"] or "—") + (
        f" ({r['probe_sun_error_deg']:.2f}°)" if r["probe_sun_error_deg"] is not None else "")]
            + [f"{r[lab]['object_ssim']:.4f} / {r[lab]['shadow_ssim']:.4f}" if lab in r else "—" for lab in labels]
            for r in rows]
    body.append(["mean", "", ""] + [f"**{mean(lab, 'object_ssim'):.4f}** / **{mean(lab, 'shadow_ssim'):.4f}**"
                                    for lab in labels])
    d = [r[labels[0]]["object_ssim"] - r[labels[1]]["object_ssim"] for r in rows]
    text = harness.markdown_table(header, body) + (
        f"\n\nObject SSIM with the probe's sun minus without it: mean {np.mean(d):+.4f}, "
        f"largest |difference| {np.max(np.abs(d)):.4f} over {len(rows)} cases.")
    return rows, text


def choices(benches, hdri: Path):
    from sunlit.colour import LUMA
    from sunlit.io.images import read_image
    from sunlit.lighting.envmap.equirect import equirect_directions, equirect_solid_angle
    from sunlit.lighting.envmap.irradiance import shading_from_envmap
    from sunlit.lighting.sources.sun_disk import SunDiskParams, without_sun
    panos = {n: read_image(hdri / n)[..., :3] for n in ("quarry_01_1k.hdr", "spruit_sunrise_1k.hdr")}
    probes = []
    for bench in benches:
        for case in harness.case_dirs(bench, "gt/envmap_without_sun.exr"):
            info = json.loads((case / "case.json").read_text())
            if info["probe_sun"]["visible_fraction"] > 0:
                probes.append((read_image(case / "scene" / "envmap.exr"),
                               read_image(case / "gt" / "envmap_without_sun.exr"),
                               np.asarray(info["up_cam"]), np.asarray(info["sun_direction_cam"])))
    rows = []
    for label, ratio in (("off", 1e6), ("8x", 8.0), ("4x (default)", 4.0), ("2x", 2.0)):
        p = SunDiskParams(halo_ratio=ratio)
        row = {"halo": label}
        for n, pano in panos.items():
            out, d, _ = without_sun(pano, params=p)
            H, W = pano.shape[:2]
            c = equirect_directions(W, H) @ d.direction
            cap, ring = c > np.cos(np.radians(5)), (c <= np.cos(np.radians(5))) & (c > np.cos(np.radians(10)))
            sky = np.median(out[ring] @ LUMA)
            left = float((np.maximum(out[cap] @ LUMA - sky, 0) * equirect_solid_angle(W, H)[cap]).sum())
            row[n] = {"removed": float(d.irradiance @ LUMA), "left_within_5deg": left, "pixels": d.pixels}
        err = [abs(float(shading_from_envmap(without_sun(env, near=v, params=p)[0], up[None])[0] @ LUMA)
                   / float(shading_from_envmap(sunless, up[None])[0] @ LUMA) - 1) for env, sunless, up, v in probes]
        row["probes_S_env_error_median"], row["probes_S_env_error_max"] = float(np.median(err)), float(np.max(err))
        rows.append(row)
    table = harness.markdown_table(
        ["halo", "quarry: removed / left within 5° / pixels", "spruit: removed / left within 5° / pixels",
         f"probes ({len(probes)}): S_env error median / max"],
        [[r["halo"]] + [f"{r[n]['removed']:.3f} / {r[n]['left_within_5deg']:.3f} / {r[n]['pixels']}" for n in panos]
         + [f"{100 * r['probes_S_env_error_median']:.3f}% / {100 * r['probes_S_env_error_max']:.2f}%"] for r in rows])
    return rows, table


def build_parser():
    ap = harness.parser(__doc__, json=True, out=True)
    sub = ap.add_subparsers(dest="what", required=True)
    p = sub.add_parser("panoramas")
    p.add_argument("--hdri", type=Path, default=harness.SHARED_DATA / "hdri")
    p = sub.add_parser("probes")
    p.add_argument("bench", type=Path)
    p.add_argument("--cases", type=int)
    p = sub.add_parser("sunless")
    p.add_argument("bench", type=Path)
    p.add_argument("out_bench", type=Path)
    p = sub.add_parser("choices")
    p.add_argument("benches", nargs="+", type=Path)
    p.add_argument("--hdri", type=Path, default=harness.SHARED_DATA / "hdri")
    p = sub.add_parser("compare")
    p.add_argument("runs", nargs="+", type=Path, help="results folders: with the probe's sun, without, [before]")
    return ap


def main(argv=None):
    args = build_parser().parse_args(argv)
    if args.what == "panoramas":
        rows, text = panoramas(args.hdri)
    elif args.what == "probes":
        rows, text = probes(args.bench, args.cases)
    elif args.what == "choices":
        rows, text = choices(args.benches, args.hdri)
    elif args.what == "sunless":
        rows, text = sunless(args.bench, args.out_bench)
    else:
        if not 2 <= len(args.runs) <= 3:
            raise SystemExit("compare: two or three results folders")
        rows, text = compare(args.runs)
    harness.report(args, "probe_sun_eval", rows, text)


if __name__ == "__main__":
    main()
