"""Procedural sunlit outdoor scenes for the benchmark (``--kind outdoor``).

Ground (paving tiles, plain asphalt or grass-like), a bright sky, and
occluders that cast the complex shadows the outdoor paper is about: a fence
of slats, poles, and a tree (trunk plus a canopy of leaf blocks giving dappled
light). The sky is the outdoor paper's model (§2.1): a Perez sky of random
turbidity (2-5) and bluish zenith radiance (R <= G <= B), and the sun is
warm (R >= G >= B), as the paper's colour constraints assume; the camera looks
down 8-20 degrees so the horizon and some sky are usually in view. The true
sky parameters go into ``case.json`` (``sky``), the scene folder keeps to
SPEC. As for rooms, the insertion point is a ground point the camera sees
in the lower middle of the image, and the occluder is put between it and the
sun so a real shadow edge crosses the object.
"""
from __future__ import annotations

import numpy as np

from sunlit.bench.rooms import segment_hits_box
from sunlit.bench.synthetic import Box, SyntheticScene

GROUNDS = [("tiles", (0.50, 0.48, 0.45), (0.38, 0.36, 0.34)),
           ("plain", (0.20, 0.20, 0.21), (0.20, 0.20, 0.21)),
           ("wood", (0.18, 0.30, 0.10), (0.12, 0.22, 0.07)),
           ("tiles", (0.55, 0.40, 0.30), (0.45, 0.32, 0.24))]


def _fence(rng, P, v_h, d, height):
    """Slats across the sun's horizontal direction, ``d`` metres from P."""
    side = np.array([-v_h[1], v_h[0], 0.0])
    base = P + d * np.append(v_h, 0.0)
    slat_w, gap = rng.uniform(0.06, 0.12), rng.uniform(0.05, 0.12)
    n = int(2.4 / (slat_w + gap))
    col = tuple(rng.uniform(0.3, 0.6, 3))
    boxes = []
    for k in range(-n // 2, n // 2 + 1):
        c = base + side * k * (slat_w + gap)
        sx = abs(side[0]) * slat_w + abs(v_h[0]) * 0.03
        sy = abs(side[1]) * slat_w + abs(v_h[1]) * 0.03
        boxes.append(Box((c[0], c[1], height / 2), (max(sx, 0.03), max(sy, 0.03), height), col))
    rail = base
    boxes.append(Box((rail[0], rail[1], height * 0.8),
                     (abs(side[0]) * 2.6 + 0.04, abs(side[1]) * 2.6 + 0.04, 0.05), col))
    return boxes


def _tree(rng, P, v, trunk_height):
    """A trunk and a canopy of leaf blocks around the sun ray above P."""
    t = (trunk_height + 0.8) / v[2]
    C = P + t * v
    boxes = []
    for _ in range(int(rng.integers(60, 110))):
        off = rng.normal(0, [0.7, 0.7, 0.35])
        s = rng.uniform(0.12, 0.3, 3)
        boxes.append(Box(tuple(C + off), tuple(s), (0.15, 0.3, 0.1)))
    foot = C.copy()
    foot[:2] += rng.normal(0, 0.3, 2)
    boxes.append(Box((foot[0], foot[1], trunk_height / 2 + 0.4), (0.2, 0.2, trunk_height + 0.8), (0.3, 0.22, 0.15)))
    return boxes


def _poles(rng, P, v_h, d, height):
    side = np.array([-v_h[1], v_h[0], 0.0])
    boxes = []
    for k in range(int(rng.integers(1, 4))):
        c = P + d * np.append(v_h, 0.0) + side * rng.uniform(-0.3, 0.3) * (k + 1)
        w = rng.uniform(0.06, 0.15)
        boxes.append(Box((c[0], c[1], height / 2), (w, w, height), (0.4, 0.4, 0.42)))
    return boxes


def random_outdoor(rng, width=512, height=384, samples=32, max_tries=200):
    """One random sunlit outdoor scene and the ground pixel to insert at."""
    for _ in range(max_tries):
        g = GROUNDS[rng.integers(len(GROUNDS))]
        spec = SyntheticScene(
            width=width, height=height, fov_deg=rng.uniform(50, 65),
            camera_position=(0.0, 0.0, rng.uniform(1.4, 1.8)),
            camera_pitch_deg=rng.uniform(-20, -8), camera_yaw_deg=rng.uniform(-30, 30),
            floor_texture=g[0], floor_albedo=g[1], floor_albedo2=g[2],
            floor_checker_size=rng.uniform(0.4, 0.8) if g[0] == "tiles" else rng.uniform(0.05, 0.1),
            sky_model="perez", sky_turbidity=float(rng.uniform(2.0, 5.0)),
            sky_zenith=tuple(np.array([rng.uniform(0.45, 0.65), rng.uniform(0.65, 0.8), 1.0])
                             * rng.uniform(0.1, 0.2)),
            sun_color=(1.0, rng.uniform(0.9, 0.97), rng.uniform(0.78, 0.9)),
            ground_color=(0.15, 0.14, 0.12), sun_irradiance=float(rng.uniform(2.5, 4.5)),
            samples=samples, seed=int(rng.integers(1 << 30)))
        col, row = int(rng.uniform(0.3, 0.7) * width), int(rng.uniform(0.6, 0.88) * height)
        P = spec.floor_point_room(col, row)
        if P is None:
            continue
        e, a = np.radians(rng.uniform(25, 60)), rng.uniform(0, 2 * np.pi)
        v = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        v_h = v[:2] / np.linalg.norm(v[:2])
        kind = rng.choice(["fence", "tree", "poles"])
        if kind == "fence":
            h = rng.uniform(1.2, 1.8)
            occ = _fence(rng, P, v_h, rng.uniform(0.35, 0.85) * h / np.tan(e), h)
        elif kind == "tree":
            occ = _tree(rng, P, v, rng.uniform(2.0, 3.0))
        else:
            h = rng.uniform(2.0, 3.5)
            occ = _poles(rng, P, v_h, rng.uniform(0.3, 0.8) * h / np.tan(e), h)
        cam_pos = np.asarray(spec.camera_position)
        if any(segment_hits_box(cam_pos, P + [0, 0, 0.2], b, pad=0.05) for b in occ):
            continue
        if any(np.hypot(*(np.asarray(b.center[:2]) - P[:2])) < 0.45 and b.center[2] - b.size[2] / 2 < 0.6
               for b in occ):
            continue
        spec.boxes = occ
        spec.sun_dir_room = tuple(v)
        spec.insert_point = tuple(P)
        return spec, (col, row)
    raise RuntimeError("could not place an outdoor scene; try another seed")


def true_ground_ratio(case_json: dict, width: int = 512) -> float:
    """The true sun / sky irradiance ratio on open ground (luminance) of an
    outdoor case: the sun's irradiance times cos, over the Perez sky of the
    case's turbidity and zenith radiance integrated over the hemisphere
    directly (not through SH)."""
    from sunlit.colour import luminance
    from sunlit.lighting.envmap import equirect_directions, equirect_solid_angle
    from sunlit.lighting.sky import sky_envmap
    up, v = np.array(case_json["up_cam"]), np.array(case_json["sun_direction_cam"])
    sky = case_json["sky"]
    env = sky_envmap(v, up, sky["zenith_radiance"], turbidity=sky["turbidity"], width=width)
    d, w = equirect_directions(width, width // 2), equirect_solid_angle(width, width // 2)
    E_sky = (env * (np.maximum(d @ up, 0) * w)[..., None]).sum((0, 1))
    E_sun = np.asarray(case_json["sun_irradiance_rgb"]) * max(float(v @ up), 0.0)
    return float(luminance(E_sun) / luminance(E_sky))


def pole_lines(camera, plane, sun_dir, h: float = 1.5):
    """What a user draws for ``--sun-lines``, simulated: a virtual ``h``-metre
    vertical pole at the plane's point, its top and its shadow's tip projected
    with ``camera`` and rounded to the clicked pixels, given as ``--at`` takes
    them (SPEC: integers are pixel centres; the continuous coordinate is +0.5).
    Returns the object line (base, top) and the shadow line (base, tip), (2, 2) each."""
    base = np.asarray(plane.point, np.float64)
    top = base + h * np.asarray(plane.normal)
    tip = top - np.asarray(sun_dir) * (h / float(np.asarray(sun_dir) @ plane.normal))
    uv = np.floor(camera.project(np.stack([base, top, tip])))
    return np.stack([uv[0], uv[1]]), np.stack([uv[0], uv[2]])


def sun_lines_text(obj, shd) -> str:
    """``--sun-lines`` text for two (2, 2) lines."""
    return ";".join(",".join(f"{x:.1f}" for x in np.ravel(ln)) for ln in (obj, shd))
