"""Procedural sunlit rooms for the benchmark (LightSOC-style, projective-shading
paper §4.1), as :class:`~sunlit.bench.synthetic.SyntheticScene` descriptions.

A room (+Z up, floor z = 0, camera near the front wall looking in) has
walls, a ceiling and one window in the left, right or back wall, with a frame
plus mullions or blinds; 0-3 pieces of furniture (table, chair, shelf); a sky
seen through the window (a Cycles portal guides its sampling); optionally a
dim lamp. The insertion point is a floor point the camera sees in the lower
middle of the image, and the sun is aimed from it at the edge of a window bar,
so a real shadow edge crosses the object (the case the method is for).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sunlit.bench.synthetic import Box, SyntheticScene

T_WALL = 0.1          # wall thickness
PALE = [(0.75, 0.72, 0.66), (0.68, 0.70, 0.72), (0.78, 0.74, 0.70), (0.62, 0.66, 0.60)]
FLOORS = [("wood", (0.42, 0.28, 0.16), (0.30, 0.19, 0.10)),
          ("tiles", (0.62, 0.60, 0.56), (0.30, 0.30, 0.32)),
          ("plain", (0.45, 0.45, 0.48), (0.45, 0.45, 0.48)),
          ("wood", (0.55, 0.42, 0.28), (0.40, 0.29, 0.18)),
          ("tiles", (0.55, 0.35, 0.25), (0.70, 0.62, 0.50))]


@dataclass
class Window:
    wall: str            # "left" | "right" | "back"
    u0: float            # opening along the wall (room x for back, room y for sides)
    u1: float
    z0: float            # sill height
    z1: float            # lintel height
    bars: list           # Box list: frame, mullions or slats
    edges: list          # points (room frame) on bar edges the sun may graze


def wall_plane(wall, room):
    """(origin, along, inward) of a wall ("left", "right", "back" or "front", the wall behind the
    camera) of the room (W, D): u runs along ``along`` from ``origin``."""
    W, D = room
    if wall == "left":
        return np.array([-W / 2, 0, 0]), np.array([0.0, 1.0, 0.0]), np.array([1.0, 0, 0])
    if wall == "right":
        return np.array([W / 2, 0, 0]), np.array([0.0, 1.0, 0.0]), np.array([-1.0, 0, 0])
    if wall == "front":
        return np.array([0, 0.0, 0]), np.array([1.0, 0.0, 0.0]), np.array([0, 1.0, 0])
    return np.array([0, D, 0]), np.array([1.0, 0.0, 0.0]), np.array([0, -1.0, 0])


def wall_point(wall, room, u, z):
    origin, along, _ = wall_plane(wall, room)
    p = origin + u * along
    p[2] = z
    return p


def window_bar(wall, room, u0, u1, z0, z1, depth=0.06, albedo=(0.85, 0.85, 0.82)):
    """A box in the window plane spanning [u0,u1] x [z0,z1]."""
    origin, along, inward = wall_plane(wall, room)
    c = origin + 0.5 * (u0 + u1) * along + 0.02 * inward
    c[2] = 0.5 * (z0 + z1)
    size = np.abs(along) * (u1 - u0) + np.abs(inward) * depth + np.array([0, 0, z1 - z0])
    return Box(center=tuple(c), size=tuple(size), albedo=albedo)


def make_window(rng, wall, room, height):
    W, D = room
    span = (W if wall == "back" else D)
    lo = (-W / 2 if wall == "back" else 0.0)
    ww = rng.uniform(1.0, min(2.2, span - 1.2))
    u0 = rng.uniform(lo + 0.5, lo + span - 0.5 - ww) if wall == "back" else rng.uniform(1.0, span - 0.4 - ww)
    u1 = u0 + ww
    z0 = rng.uniform(0.5, 0.9)
    z1 = min(height - 0.25, z0 + rng.uniform(1.1, 1.6))
    t = rng.uniform(0.05, 0.08)
    bars, edges = [], []
    # frame
    bars += [window_bar(wall, room, u0, u1, z0, z0 + t), window_bar(wall, room, u0, u1, z1 - t, z1),
             window_bar(wall, room, u0, u0 + t, z0, z1), window_bar(wall, room, u1 - t, u1, z0, z1)]
    if rng.uniform() < 0.6:           # mullions
        for k in range(rng.integers(1, 3)):
            um = u0 + (k + 1) * ww / (rng.integers(2, 4) if k == 0 else 3)
            um = min(max(um, u0 + 0.2), u1 - 0.2)
            bars.append(window_bar(wall, room, um - t / 2, um + t / 2, z0, z1))
            for z in np.linspace(z0 + 0.2, z1 - 0.2, 4):
                edges += [wall_point(wall, room, um - t / 2, z), wall_point(wall, room, um + t / 2, z)]
        if rng.uniform() < 0.5:
            zm = 0.5 * (z0 + z1)
            bars.append(window_bar(wall, room, u0, u1, zm - t / 2, zm + t / 2))
            for u in np.linspace(u0 + 0.2, u1 - 0.2, 4):
                edges += [wall_point(wall, room, u, zm - t / 2), wall_point(wall, room, u, zm + t / 2)]
    else:                              # blinds: horizontal slats over the upper part
        gap = rng.uniform(0.07, 0.12)
        zb = rng.uniform(z0 + 0.3, z0 + 0.6)
        for z in np.arange(z1 - t - gap, zb, -gap):
            bars.append(window_bar(wall, room, u0 + t, u1 - t, z - 0.012, z + 0.012, depth=0.05,
                             albedo=(0.8, 0.78, 0.72)))
            for u in np.linspace(u0 + 0.25, u1 - 0.25, 3):
                edges.append(wall_point(wall, room, u, z - 0.012))
        edges += [wall_point(wall, room, u0 + t, z) for z in np.linspace(z0 + 0.2, z1 - 0.2, 4)]
        edges += [wall_point(wall, room, u1 - t, z) for z in np.linspace(z0 + 0.2, z1 - 0.2, 4)]
    if not edges:
        edges = [wall_point(wall, room, u0 + t, z) for z in np.linspace(z0 + 0.2, z1 - 0.2, 5)]
        edges += [wall_point(wall, room, u1 - t, z) for z in np.linspace(z0 + 0.2, z1 - 0.2, 5)]
    return Window(wall, u0, u1, z0, z1, bars, edges)


def wall_boxes(room, height, window, albedo):
    """Four walls (one with the window opening) and the ceiling."""
    W, D = room
    h, t = height, T_WALL
    boxes = [Box((0, D + t / 2, h / 2), (W + 2 * t, t, h), albedo) if window.wall != "back" else None,
             Box((0, -t / 2, h / 2), (W + 2 * t, t, h), albedo),
             Box((-W / 2 - t / 2, D / 2, h / 2), (t, D, h), albedo) if window.wall != "left" else None,
             Box((W / 2 + t / 2, D / 2, h / 2), (t, D, h), albedo) if window.wall != "right" else None,
             Box((0, D / 2, h + t / 2), (W + 2 * t, D + 2 * t, t), (0.85, 0.85, 0.85))]
    boxes = [b for b in boxes if b is not None]
    span_lo, span_hi = (-W / 2 - t, W / 2 + t) if window.wall == "back" else (0.0, D)
    pieces = [(span_lo, window.u0, 0, h), (window.u1, span_hi, 0, h),
              (window.u0, window.u1, 0, window.z0), (window.u0, window.u1, window.z1, h)]
    boxes += [wall_piece(window.wall, room, *piece, albedo) for piece in pieces]
    return [b for b in boxes if b is not None]


def wall_piece(wall, room, u0, u1, z0, z1, albedo, texture=None):
    """The part [u0, u1] x [z0, z1] of a wall (:data:`T_WALL` thick, outside the room), or None if empty."""
    if u1 - u0 < 1e-3 or z1 - z0 < 1e-3:
        return None
    origin, along, inward = wall_plane(wall, room)
    t = T_WALL
    c = origin + 0.5 * (u0 + u1) * along - inward * t / 2
    c[2] = 0.5 * (z0 + z1)
    size = np.abs(along) * (u1 - u0) + np.abs(inward) * t + np.array([0, 0, z1 - z0])
    return Box(tuple(c), tuple(size), albedo, texture)


def furniture(rng, room, keep_clear, n):
    """Tables, chairs and shelves, away from the points in ``keep_clear``."""
    W, D = room
    out = []
    wood = [(0.35, 0.22, 0.12), (0.5, 0.38, 0.25), (0.25, 0.25, 0.28), (0.6, 0.55, 0.5)]
    for _ in range(n * 6):
        if len(out) >= n:
            break
        kind = rng.choice(["table", "chair", "shelf"])
        x, y = rng.uniform(-W / 2 + 0.6, W / 2 - 0.6), rng.uniform(1.2, D - 0.5)
        if any(np.hypot(x - p[0], y - p[1]) < 1.0 for p in keep_clear):
            continue
        col = wood[rng.integers(len(wood))]
        if kind == "table":
            a, b, ht = rng.uniform(0.8, 1.4), rng.uniform(0.5, 0.8), rng.uniform(0.7, 0.76)
            parts = [Box((x, y, ht - 0.02), (a, b, 0.04), col)]
            parts += [Box((x + sx * (a / 2 - 0.05), y + sy * (b / 2 - 0.05), (ht - 0.04) / 2),
                          (0.05, 0.05, ht - 0.04), col) for sx in (-1, 1) for sy in (-1, 1)]
        elif kind == "chair":
            s, ht = 0.42, 0.45
            parts = [Box((x, y, ht), (s, s, 0.04), col), Box((x, y + s / 2, ht + 0.4), (s, 0.04, 0.8), col)]
            parts += [Box((x + sx * (s / 2 - 0.03), y + sy * (s / 2 - 0.03), ht / 2), (0.04, 0.04, ht), col)
                      for sx in (-1, 1) for sy in (-1, 1)]
        else:
            a, ht = rng.uniform(0.6, 1.0), rng.uniform(1.2, 1.9)
            y = D - 0.2
            if any(np.hypot(x - p[0], y - p[1]) < 1.0 for p in keep_clear):
                continue
            parts = [Box((x, y, ht / 2), (a, 0.3, ht), col)]
        out.append(parts)
    return [b for parts in out for b in parts]


def segment_hits_box(p, q, box, pad=0.02):
    """Whether segment p-q passes through the (padded) box (in its own frame if it is turned)."""
    c, s = np.asarray(box.center), np.asarray(box.size) / 2 + pad
    if box.yaw_deg:
        p, q, c = box.to_local(p), box.to_local(q), np.zeros(3)
    d = q - p
    t0, t1 = 0.0, 1.0
    for k in range(3):
        if abs(d[k]) < 1e-12:
            if abs(p[k] - c[k]) > s[k]:
                return False
            continue
        a, b = (c[k] - s[k] - p[k]) / d[k], (c[k] + s[k] - p[k]) / d[k]
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
        if t0 > t1:
            return False
    return True


def random_room(rng, width=512, height=384, samples=32, max_tries=200):
    """One random sunlit room and the floor pixel to insert at: (spec, (col, row))."""
    for _ in range(max_tries):
        room = (rng.uniform(4.0, 6.0), rng.uniform(4.5, 7.0))
        H = rng.uniform(2.5, 3.0)
        W, D = room
        fl = FLOORS[rng.integers(len(FLOORS))]
        spec = SyntheticScene(
            width=width, height=height, fov_deg=rng.uniform(55, 70),
            camera_position=(rng.uniform(-W / 6, W / 6), 0.35, rng.uniform(1.3, 1.7)),
            camera_pitch_deg=rng.uniform(-38, -22), camera_yaw_deg=rng.uniform(-20, 20),
            floor_texture=fl[0], floor_albedo=fl[1], floor_albedo2=fl[2],
            floor_checker_size=rng.uniform(0.3, 0.6) if fl[0] == "tiles" else rng.uniform(0.12, 0.25),
            sky_color=tuple(np.array([0.55, 0.7, 1.0]) * rng.uniform(0.6, 1.4)),
            ground_color=(0.12, 0.11, 0.10), sun_irradiance=float(rng.uniform(3.0, 6.0)),
            samples=samples, seed=int(rng.integers(1 << 30)))
        # insertion point: a floor pixel in the lower middle of the image
        col, row = int(rng.uniform(0.3, 0.7) * width), int(rng.uniform(0.55, 0.85) * height)
        P = spec.floor_point_room(col, row)
        if P is None:
            continue
        if not (-W / 2 + 0.6 < P[0] < W / 2 - 0.6 and 1.0 < P[1] < D - 0.6):
            continue
        wall = rng.choice(["left", "right", "back"], p=[0.35, 0.35, 0.3])
        win = make_window(rng, wall, room, H)
        target = np.asarray(win.edges[rng.integers(len(win.edges))], float)
        target += rng.normal(0, 0.01, 3)
        v = target - P
        v /= np.linalg.norm(v)
        elevation = np.degrees(np.arcsin(v[2]))
        if not 18 <= elevation <= 65:
            continue
        keep = [P, P + 0.5 * (target - P)]
        boxes = wall_boxes(room, H, win, PALE[rng.integers(len(PALE))]) + win.bars
        furn = [b for b in furniture(rng, room, keep, int(rng.integers(0, 4)))
                if not segment_hits_box(P + 0.6 * v * 0, target - 0.05 * v, b)]
        spec.boxes = boxes + furn
        spec.sun_dir_room = tuple(v)
        spec.insert_point = tuple(P)
        origin, along, inward = wall_plane(wall, room)
        centre = origin + 0.5 * (win.u0 + win.u1) * along - inward * 0.12
        centre[2] = 0.5 * (win.z0 + win.z1)
        spec.portals = [(tuple(centre), (win.u1 - win.u0, win.z1 - win.z0), tuple(inward))]
        if rng.uniform() < 0.4:
            spec.lamps = [((rng.uniform(-W / 3, W / 3), rng.uniform(1.5, D - 1), H - 0.3),
                           float(rng.uniform(15, 50)), (1.0, 0.85, 0.7))]
        return spec, (col, row)
    raise RuntimeError("could not place a room; try another seed")


def add_clutter(spec, pixel, object_height: float, footprint: float, count=(6, 11)) -> dict:
    """The ``cluttered`` profile: a dev room (as drawn, same stream) with its walls textured
    and textured boxes standing behind the insertion point, what refraction and reflection in
    the object see in a lived-in room. Drawn from their own stream (``[spec.seed, 32]``), so the
    room, the object and every later draw are the dev case's; a box is kept only if the case
    still passes the validity check with it (the sun's path, the object's footprint, the
    camera). Returns the record of what was added."""
    from sunlit.bench.validity import check_case
    from sunlit.scene.description import BandsTexture, CheckerTexture, NoiseTexture
    rng = np.random.default_rng([int(spec.seed), 32])

    def texture():
        c1 = tuple(rng.uniform(0.1, 0.85, 3))
        c2 = tuple(np.clip(np.asarray(c1) * rng.uniform(0.3, 0.7), 0, 1))
        pick = rng.integers(3)
        if pick == 0:
            return CheckerTexture(c1, c2, square_size=float(rng.uniform(0.04, 0.2)))
        if pick == 1:
            return NoiseTexture(c1, c2, scale_size=float(rng.uniform(0.03, 0.15)))
        return BandsTexture(c1, c2, band_size=float(rng.uniform(0.03, 0.12)))
    walls = [i for i, b in enumerate(spec.boxes) if tuple(b.albedo) in PALE]
    for i in walls:
        b = spec.boxes[i]
        spec.boxes[i] = Box(b.center, b.size, b.albedo, texture(), b.yaw_deg)
    P = np.asarray(spec.insert_point, float)
    away = P[:2] - np.asarray(spec.camera_position, float)[:2]
    away /= max(np.linalg.norm(away), 1e-9)
    side = np.array([-away[1], away[0]])
    kept = 0
    for _ in range(int(rng.integers(*count))):
        s = (rng.uniform(0.15, 0.6), rng.uniform(0.15, 0.6), rng.uniform(0.2, 1.1))
        xy = P[:2] + away * rng.uniform(0.5, 2.2) + side * rng.uniform(-1.5, 1.5)
        box = Box((float(xy[0]), float(xy[1]), s[2] / 2), s, tuple(rng.uniform(0.1, 0.85, 3)), texture(),
                  yaw_deg=float(rng.uniform(0, 90)))
        spec.boxes.append(box)
        if not check_case(spec, pixel, object_height, footprint, indoor=True)["ok"]:
            spec.boxes.pop()
            continue
        kept += 1
    return {"clutter_boxes": kept, "textured_walls": len(walls)}
