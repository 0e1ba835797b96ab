"""The sun a given envmap shows (a light probe shot in sunlight), for the insertion methods: found,
taken out of the envmap and recorded, so it is counted once -- by the sunlight map or the sun light
-- and not a second time in ``S_env`` (projective-shading Eq. 2, "excluding the sun") or the
environment the object is lit with (the outdoor paper's HDR environment with the sun apart).

:func:`probe_sun_step` on a scene folder (its ``envmap`` replaced in place), :func:`probe_sun` on an
array (the multi-view probe), both through :func:`sunlit.lighting.sources.sun_disk.without_sun`:

- the probe shows the sun: its disk and halo are filled from the sky around; its direction is the
  sun's when none is given; its irradiance is the sun's when none is given and the disk is not
  clipped (a clipped disk's irradiance is only a lower bound: the method's own, from the shading,
  is used instead);
- it shows none (overcast, indoors, the sun hidden) or only lamps: nothing is removed;
- a sun direction is given and the probe shows a compact light near it: that one is removed (the
  others stay in the envmap); none near it: nothing is removed (a warning when the probe shows a
  sun elsewhere);
- two comparable suns and no direction: an error naming ``--sun-dir``.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from sunlit.errors import InputFileError, SunlitWarning
from sunlit.lighting.sources.sun_disk import SunDisk, SunDiskParams, without_sun

#: ``sun_direction_source`` when the probe's disk gives the sun's direction.
PROBE_SOURCE = "envmap sun disk"
FILL = "harmonic (Laplace) fill from the pixels around the disk and its halo"


@dataclass
class ProbeSun:
    """What :func:`probe_sun` found and removed. ``disk`` is None when nothing was removed;
    ``record`` is the JSON record (``envmap_sun``)."""

    disk: SunDisk | None
    record: dict

    @property
    def direction(self):
        """The disk's direction (towards the sun, the envmap's axes), or None."""
        return None if self.disk is None else self.disk.direction

    @property
    def irradiance(self):
        """The removed irradiance when it measures the sun (a disk that is not clipped), or None."""
        return None if self.disk is None or self.disk.clipped else self.disk.irradiance


def probe_sun(env, given_direction=None, name: str = "envmap.exr", remedy: str = "--sun-dir X,Y,Z",
              params: SunDiskParams | None = None):
    """The envmap without its sun and what was removed.

    Parameters
    ----------
    env : (H, W, C) radiance, SPEC equirect axes
    given_direction : (3,) or None
        The sun's direction given otherwise, in the envmap's axes: picks the sun among the probe's
        compact lights.
    name : str
        The envmap's file, for messages.
    remedy : str
        The flag that gives the sun's direction, for the two-suns message.
    params : SunDiskParams

    Returns
    -------
    (envmap float32, ProbeSun)

    Raises
    ------
    InputFileError
        When the probe shows two comparable suns and no direction is given.
    """
    out, disk, search = without_sun(env, given_direction, params)
    if search.status == "two suns":
        where = "; ".join("(" + ", ".join(f"{x:.3f}" for x in c.direction) + ")" for c in search.rivals)
        raise InputFileError(f"{name} shows {len(search.rivals)} suns of comparable strength, at {where}; give "
                             f"{remedy} (towards the sun, camera space) to say which one is the sun: it is taken "
                             "out of the envmap, the others stay in it as lights")
    rec = {**search.record(), "removed": disk is not None, "fill": FILL if disk is not None else None}
    if disk is not None:
        rec.update(disk.record())
        rec["irradiance_is_lower_bound"] = disk.clipped
    if given_direction is not None:
        g = np.asarray(given_direction, np.float64)
        g = g / np.linalg.norm(g)
        rec["given_direction"] = g.tolist()
        if disk is not None:
            rec["angle_to_given_deg"] = float(np.degrees(np.arccos(np.clip(disk.direction @ g, -1, 1))))
        elif search.unmatched is not None:
            ang = float(np.degrees(np.arccos(np.clip(search.unmatched.direction @ g, -1, 1))))
            rec["unmatched_direction"] = search.unmatched.direction.tolist()
            warnings.warn(f"{name} shows a sun {ang:.0f} deg from the given sun direction; it is left in the envmap "
                          "(check the direction)", SunlitWarning, stacklevel=2)
    return out, ProbeSun(disk, rec)


def envmap_name(scene) -> str:
    """The scene folder's envmap file, for messages."""
    if scene.path is None:
        return "envmap.exr"
    for n in ("envmap.exr", "envmap.hdr"):
        if (scene.path / n).exists():
            return str(scene.path / n)
    return str(scene.path / "envmap.exr")


def probe_sun_step(scene, given_direction=None) -> ProbeSun | None:
    """:func:`probe_sun` on the scene folder's given envmap, replaced in place by the envmap without
    its sun; None when the folder has no envmap."""
    if scene.envmap is None:
        return None
    scene.envmap, found = probe_sun(scene.envmap, given_direction, envmap_name(scene))
    return found


def sun_irradiance(scene, probe: ProbeSun | None):
    """The sun's irradiance the folder gives (RGB, lighting.json's ``sun_irradiance``), else the
    probe's measured one (a disk that was not clipped), else None; with its source."""
    if "sun_irradiance" in scene.lighting:
        return np.broadcast_to(np.asarray(scene.lighting["sun_irradiance"], np.float64), (3,)).copy(), \
            "lighting.json sun_irradiance"
    if probe is not None and probe.irradiance is not None:
        return np.asarray(probe.irradiance, np.float64), "envmap sun disk (removed irradiance)"
    return None, None


__all__ = ["FILL", "PROBE_SOURCE", "ProbeSun", "envmap_name", "probe_sun", "probe_sun_step", "sun_irradiance"]
