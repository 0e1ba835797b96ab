"""The keyframed path of ``sunlit animate``:
``{"fps": 24, "keyframes": [{"frame": 0, "at": [col, row], "rotate": 0, "lift": 0}, ...]}``
(or the keyframe list alone): pixels of the photo where the object stands at
given frames, optionally ``rotate`` (degrees about the up axis) and ``lift``
(scene units above the ground)."""
from __future__ import annotations

import math

from sunlit.errors import InputFileError
from sunlit.io.files import read_json

MAX_FRAME_NUMBER = 1_000_000


def parse_keyframes(data, source: str, max_frames: int) -> dict:
    """Check parsed keyframes; returns ``{"fps", "keyframes", "frames"}``
    with the keyframes sorted by frame and ``frames`` their count (first to
    last), at most ``max_frames``."""
    if isinstance(data, list):
        data = {"keyframes": data}
    keys = data.get("keyframes") if isinstance(data, dict) else None
    if not isinstance(keys, list) or len(keys) < 2:
        raise InputFileError(f"--path {source}: needs 'keyframes', a list of at least two "
                             '{"frame": N, "at": [col, row]} entries')
    out = []
    for i, k in enumerate(keys):
        try:
            f = k["frame"]
            if isinstance(f, bool) or not float(f).is_integer():
                raise ValueError
            f = int(f)
            at = [float(x) for x in k["at"]]
            rot = float(k.get("rotate", 0.0))
            lift = float(k.get("lift", 0.0))
        except (KeyError, TypeError, ValueError, OverflowError):
            raise InputFileError(f"--path {source}: keyframe {i} must have an integer 'frame' and "
                                 "'at': [col, row] (optional 'rotate', 'lift' numbers)") from None
        if (len(at) != 2 or not 0 <= f <= MAX_FRAME_NUMBER
                or not all(math.isfinite(x) and abs(x) < 1e7 for x in [*at, rot, lift])):
            raise InputFileError(f"--path {source}: keyframe {i} has a bad frame (0..{MAX_FRAME_NUMBER}) "
                                 "or position")
        out.append({"frame": f, "at": at, "rotate": rot, "lift": lift})
    out.sort(key=lambda k: k["frame"])
    if len({k["frame"] for k in out}) != len(out):
        raise InputFileError(f"--path {source}: two keyframes share a frame number")
    fps = data.get("fps", 24)
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not 1 <= fps <= 120:
        raise InputFileError(f"--path {source}: fps must be between 1 and 120, got {fps!r}")
    frames = out[-1]["frame"] - out[0]["frame"] + 1
    if frames > max_frames:
        raise InputFileError(f"--path {source}: {frames} frames, more than the {max_frames} an animation may "
                             "have; shorten the path or split it")
    return {"fps": float(fps), "keyframes": out, "frames": frames}


def read_keyframes(path, max_frames: int) -> dict:
    """Read and check a keyframes file (:func:`parse_keyframes`)."""
    return parse_keyframes(read_json(path, "keyframes file", flag="--path"), str(path), max_frames)


__all__ = ["parse_keyframes", "read_keyframes"]
