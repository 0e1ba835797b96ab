"""The ``receivers`` profile of ``sunlit bench make`` (indoor): dev rooms
(:func:`sunlit.bench.rooms.random_room`) where the object stands near a wall
or a step, so that its shadow falls partly on a surface other than the floor
(issue 32 item 4, the projective paper's non-planar receivers).

:func:`random_room_receivers` keeps a dev room whose sun is low enough
(at most :data:`MAX_ELEVATION_DEG`) for the shadow to reach beyond the
object's footprint, and whose shadow points away from the camera (the block
then stands behind the object, not in front of it). :func:`add_receiver_block`,
once the object's height is drawn, stands a block on the floor across the
shadow's way, its near face just beyond the object's footprint: a wall
section or cabinet (0.7-1.5 m high, the shadow climbs it) or a step (0.1-0.22 m,
the shadow runs over its riser onto its top).
"""
from __future__ import annotations

import numpy as np

from sunlit.bench.rooms import PALE, random_room
from sunlit.bench.synthetic import Box

MAX_ELEVATION_DEG = 42.0
MIN_AWAY = 0.25          # the shadow's horizontal direction . the camera's horizontal forward
BLOCKS = ("wall", "step")
COLOURS = PALE + [(0.35, 0.22, 0.12), (0.5, 0.38, 0.25), (0.55, 0.55, 0.58)]


def shadow_heading(spec) -> np.ndarray:
    """The unit horizontal direction (room x, y) the object's shadow points along."""
    v = spec.sun_direction_room()
    a = -np.asarray(v[:2], np.float64)
    return a / max(float(np.linalg.norm(a)), 1e-9)


def random_room_receivers(rng, width=512, height=384, samples=32, max_tries=100):
    """A dev room (:func:`random_room`, drawn again from ``rng``) with the sun at most
    :data:`MAX_ELEVATION_DEG` high and the shadow heading away from the camera: (spec, pixel)."""
    for _ in range(max_tries):
        spec, pixel = random_room(rng, width, height, samples)
        v = spec.sun_direction_room()
        yaw = np.radians(spec.camera_yaw_deg)
        forward = np.array([-np.sin(yaw), np.cos(yaw)])
        if np.degrees(np.arcsin(v[2])) <= MAX_ELEVATION_DEG and shadow_heading(spec) @ forward >= MIN_AWAY:
            return spec, pixel
    raise RuntimeError("could not draw a room with a low sun shining away from the camera; try another seed")


def add_receiver_block(rng, spec, object_height: float, footprint: float) -> dict:
    """Stand a wall section or a step (drawn from ``rng``) across the shadow's way of an object
    ``object_height`` tall with footprint radius ``footprint`` x its height at ``spec.insert_point``;
    appended to ``spec.boxes``. Returns what was drawn (also in ``spec.draw["receiver"]``)."""
    kind = str(rng.choice(BLOCKS, p=[0.6, 0.4]))
    a = shadow_heading(spec)
    gap = float(rng.uniform(0.03, 0.12))
    r = footprint * object_height + gap                    # the near face, beyond the footprint
    if kind == "wall":
        depth, width, tall = rng.uniform(0.08, 0.3), rng.uniform(1.2, 2.2), rng.uniform(0.7, 1.5)
    else:
        depth, width, tall = rng.uniform(0.6, 1.2), rng.uniform(1.6, 2.6), rng.uniform(0.1, 0.22)
    P = np.asarray(spec.insert_point, np.float64)
    c = P[:2] + a * (r + depth / 2)
    colour = COLOURS[int(rng.integers(len(COLOURS)))]
    yaw = float(np.degrees(np.arctan2(-a[0], a[1])))       # the box's own +y along the shadow's heading
    spec.boxes = list(spec.boxes) + [Box(center=(float(c[0]), float(c[1]), tall / 2),
                                         size=(float(width), float(depth), float(tall)), albedo=colour, yaw_deg=yaw)]
    drawn = {"kind": kind, "distance": float(r), "gap": gap, "depth": float(depth), "width": float(width),
             "height": float(tall), "yaw_deg": yaw, "albedo": list(colour)}
    spec.draw = {**(spec.draw or {}), "receiver": drawn}
    return drawn
