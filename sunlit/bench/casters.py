"""Casters a multi-view reconstruction's proxy lacks (issue 29 item 1), for ``bench make --kind multiview
--profile foliage``: trees whose canopies are leaf-alpha cards (:class:`sunlit.bench.synthetic.Card`,
transparent between the leaves), thin poles with wires strung between them, and a building behind the
cameras, outside every view, whose shadow reaches into the courtyard; gravel, grass or paving on the ground
and brick facades.

Structure from motion finds few points on thin poles, wires and see-through leaves, and none on a
building no photo shows, so the proxy of §4 holds none of them; their shadows are in the true layers
(every render has every caster) and in ``truth/VIEW/shading_sun_proxy.exr``'s complement: the sun
layer rendered with the casters a proxy can hold alone (the courtyard's walls, steps, pillar and pergola).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from sunlit.bench.synthetic import Box, Card, blocked_by_boxes, paving
from sunlit.scene import BrickTexture, LeafMask, NoiseTexture

GROUNDS = ("gravel", "grass", "paving")


def ground_texture(rng, kind: str):
    """Gravel (fine grey-brown noise), grass (fine green noise) or paving (stone slabs in mortar)."""
    k = rng.uniform(0.9, 1.1)
    if kind == "gravel":
        return NoiseTexture(tuple(np.array([0.52, 0.48, 0.42]) * k), tuple(np.array([0.30, 0.28, 0.25]) * k),
                            scale_size=float(rng.uniform(0.05, 0.08)), detail=8.0)
    if kind == "grass":
        return NoiseTexture(tuple(np.array([0.20, 0.30, 0.08]) * k), tuple(np.array([0.09, 0.16, 0.04]) * k),
                            scale_size=float(rng.uniform(0.05, 0.08)), detail=8.0)
    return paving(tuple(np.array([0.50, 0.47, 0.44]) * k), tuple(np.array([0.38, 0.36, 0.35]) * k),
                  float(rng.uniform(0.4, 0.6)))


def facade_texture(rng, plane: str):
    """Red-brown bricks, or pale plaster blocks, on a wall in ``plane``."""
    if rng.uniform() < 0.6:
        k = rng.uniform(0.85, 1.1)
        return BrickTexture(tuple(np.array([0.45, 0.22, 0.15]) * k), tuple(np.array([0.32, 0.16, 0.11]) * k),
                            mortar=(0.55, 0.53, 0.50), brick_width=0.25, row_height=0.08, mortar_size=0.012,
                            plane=plane)
    return BrickTexture((0.72, 0.68, 0.60), (0.60, 0.57, 0.50), mortar=(0.45, 0.43, 0.40), brick_width=0.6,
                        row_height=0.3, mortar_size=0.015, plane=plane)


def tree(rng, base, canopy_height: float, radius: float, n_cards: int = 14):
    """A trunk (a box 0.16-0.24 m wide up to the canopy) and ``n_cards`` leaf cards of 0.5-0.8 m scattered
    in an ellipsoid of ``radius`` (0.6 x it high) round ``base + (0, 0, canopy_height)``, tilted up to 70
    degrees from the horizontal, each with its own leaf lattice."""
    base = np.asarray(base, float)
    w = float(rng.uniform(0.16, 0.24))
    trunk = Box((base[0], base[1], canopy_height / 2), (w, w, canopy_height), albedo=(0.22, 0.16, 0.11))
    cards = []
    centre = base + np.array([0.0, 0.0, canopy_height])
    for _ in range(n_cards):
        p = centre + rng.uniform(-1, 1, 3) * np.array([radius, radius, 0.6 * radius])
        tilt, az = np.radians(rng.uniform(0, 70)), rng.uniform(0, 2 * np.pi)
        n = np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])
        u = np.cross(n, [np.cos(az + 1.3), np.sin(az + 1.3), 0.3])
        u /= np.linalg.norm(u)
        v = np.cross(n, u)
        s = float(rng.uniform(0.5, 0.8))
        o = p - s / 2 * (u + v)
        mask = LeafMask(tuple(o), tuple(u), tuple(v), cell=float(rng.uniform(0.12, 0.18)),
                        angles_deg=(float(rng.uniform(0, 180)), float(rng.uniform(0, 180))))
        g = rng.uniform(0.8, 1.2)
        cards.append(Card(tuple(o), tuple(u), tuple(v), (s, s), albedo=(0.10 * g, 0.24 * g, 0.06 * g), mask=mask))
    return trunk, cards


def poles_and_wires(x0: float, x1: float, y: float, height: float = 3.6):
    """Two poles 8 cm wide at ``(x0, y)`` and ``(x1, y)``, ``height`` tall, and two wires 3 cm thick
    between them, 0.2 and 0.5 m below their tops."""
    poles = [Box((x, y, height / 2), (0.08, 0.08, height), albedo=(0.30, 0.30, 0.32)) for x in (x0, x1)]
    wires = [Box(((x0 + x1) / 2, y, height - dz), (abs(x1 - x0), 0.03, 0.03), albedo=(0.08, 0.08, 0.08))
             for dz in (0.2, 0.5)]
    return poles + wires


def building_behind(centre, sun_room, radius: float, reach: float = 3.0):
    """A building 4 m wide and 1.5 m deep ``radius`` metres from the courtyard's ``centre`` towards the
    sun (behind the cameras, which stand between), facing the centre, tall enough that its shadow reaches
    to ``reach`` metres from the centre: height ``(radius - reach) tan(elevation)``."""
    sun = np.asarray(sun_room, float)
    h_dir = sun[:2] / np.linalg.norm(sun[:2])
    tan_e = sun[2] / np.linalg.norm(sun[:2])
    height = (radius - reach) * tan_e
    c = np.asarray(centre, float)[:2] + radius * h_dir
    yaw = float(np.degrees(np.arctan2(h_dir[1], h_dir[0]))) - 90.0      # its width across the sun's azimuth
    return Box((c[0], c[1], height / 2), (4.0, 1.5, height), albedo=(0.5, 0.45, 0.4), yaw_deg=yaw)


def sun_blocked(points_room, sun_room, boxes=(), cards=()) -> np.ndarray:
    """Whether the sun ray from each room-frame point (N x 3) meets one of ``boxes`` or a leaf of ``cards``."""
    P = np.asarray(points_room, float) + 1e-4 * np.asarray(sun_room, float)
    d = np.broadcast_to(np.asarray(sun_room, float), P.shape)
    hit = blocked_by_boxes(P, d, list(boxes)) if len(boxes) else np.zeros(len(P), bool)
    for c in cards:
        hit |= c.blocks(P, d)
    return hit


def add_casters(spec, rng, centre, radius: float):
    """``spec`` (a courtyard of :func:`sunlit.bench.multiview.random_courtyard`) with the casters the proxy
    lacks, its ground and facades textured. Returns ``(spec, extra)``: ``extra`` what was added, by kind
    (``trees`` as (trunk, cards), ``wires`` the poles and wires, ``building``) and the ground's kind."""
    kind = GROUNDS[int(rng.integers(len(GROUNDS)))]
    g = ground_texture(rng, kind)
    boxes = list(spec.boxes)
    boxes[0] = dataclasses.replace(boxes[0], texture=facade_texture(rng, "xz"))     # back wall
    boxes[1] = dataclasses.replace(boxes[1], texture=facade_texture(rng, "yz"))     # side wall
    # at the views' edges, in front of the courtyard: their shadows fall on its ground (the sun is behind
    # the cameras; the shadows' offset towards the back wall is 1.3-3.6 m)
    trees = [tree(rng, (float(rng.uniform(-3.0, -2.3)), float(rng.uniform(-2.0, -1.2)), 0.0),
                  float(rng.uniform(2.2, 2.6)), float(rng.uniform(0.8, 1.0))),
             tree(rng, (float(rng.uniform(2.9, 3.6)), float(rng.uniform(-2.0, -1.2)), 0.0),
                  float(rng.uniform(2.2, 2.6)), float(rng.uniform(0.8, 1.0)))]
    wires = poles_and_wires(float(rng.uniform(-3.2, -2.8)), float(rng.uniform(3.6, 4.2)),
                            float(rng.uniform(-0.9, -0.3)))
    building = building_behind(centre, spec.sun_direction_room(), radius + 3.0)
    paving = isinstance(g, BrickTexture)
    out = dataclasses.replace(spec, boxes=boxes + [t for t, _ in trees] + wires + [building],
                              cards=[c for _, cs in trees for c in cs], floor_texture="paving" if paving else "noise",
                              floor_albedo=g.color1, floor_albedo2=g.color2,
                              floor_checker_size=g.brick_width if paving else g.scale_size)
    return out, {"trees": trees, "wires": wires, "building": building, "ground": kind,
                 "proxy_boxes": boxes[:len(spec.boxes)]}


__all__ = ["GROUNDS", "add_casters", "building_behind", "ground_texture", "poles_and_wires", "sun_blocked",
           "tree"]
