"""What the sun estimators look at: :class:`SunEvidence`, built once by :func:`gather_evidence` and
changed by nobody.

The evidence holds the scene's arrays, the receiving plane, the sunlit regions and the shadow edges
found on them (projective-shading paper §3.1.2), the walls in view, and for the outdoor estimators the
photo's sky pixels. What several estimators need and is costly to compute -- the visibility scorer and
the closed-form shading fit -- is computed on first use and kept (a cached property: a function of the
fields alone, so it is the same whichever estimator asks first).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from sunlit.geometry.directions import normalize
from sunlit.geometry.layout import wall_normals
from sunlit.geometry.pixels import valid_geometry
from sunlit.lighting.sun.regions import SunlitRegions, drop_material_patches, sunlit_mask
from sunlit.lighting.sun.response import channel_mask
from sunlit.lighting.sun.shadow_edges import mark_wall_parallel, shadow_edges


@dataclass(frozen=True, eq=False)
class SunEvidence:
    """The inputs of one sun estimate (see the module docstring).

    Attributes
    ----------
    camera : Camera
    depth : (H, W) z-depth; normal : (H, W, 3); shading : (H, W, 3) SPEC radiance units
    plane_normal : (3,) unit
        The receiving plane's normal (towards the side the camera and the sun are on).
    envmap : (h, 2h, C) or None
        A given equirectangular envmap (SPEC axes).
    receiver : (H, W) bool or None
        The receiving plane's pixels.
    point : (3,) or None
        Where the estimate looks (samples near it weigh more).
    offset : float or None
        The receiving plane ``plane_normal . X = offset`` (camera space; negative).
    min_score : float
        The visibility search's least score for an answer.
    regions : SunlitRegions or None
        The sunlit and shadowed pixels (None: no sunlit region).
    edges : tuple of ShadowEdge
        The straight shadow edges on one surface.
    walls : tuple of (3,) arrays
        The normals of the walls in view.
    notes : tuple of str
        What gathering found missing (the estimate's first notes).
    sky : (dirs (N, 3), rgb (N, 3), n_sky) or None
        The photo's sky pixels (:func:`sunlit.lighting.sky.pixels.sky_pixels`), for the sky estimators.
    up : (3,) or None
        The ground's normal the sky pixels were taken with (default ``plane_normal``).
    """

    camera: object
    depth: np.ndarray
    normal: np.ndarray
    shading: np.ndarray
    plane_normal: np.ndarray
    envmap: np.ndarray | None
    receiver: np.ndarray | None
    point: np.ndarray | None
    offset: float | None
    min_score: float
    regions: SunlitRegions | None
    edges: tuple
    walls: tuple
    notes: tuple = ()
    sky: tuple | None = None
    up: np.ndarray | None = None

    @cached_property
    def scorer(self):
        """The visibility scorer of the sunlit regions (:func:`~sunlit.lighting.sun.visibility.visibility_scorer`,
        samples near ``point`` on the receiver); None without sunlit regions."""
        from sunlit.lighting.sun.visibility import visibility_scorer
        if self.regions is None:
            return None
        return visibility_scorer(self.camera, self.depth, self.normal, self.regions, receiver=self.receiver,
                                 point=self.point)

    @cached_property
    def shading_fit(self):
        """The closed-form shading fit (:func:`~sunlit.lighting.sun.shading_fit.sun_from_shading`); None without
        sunlit regions."""
        from sunlit.lighting.sun.shading_fit import sun_from_shading
        if self.regions is None:
            return None
        return sun_from_shading(self.shading, self.normal, self.regions)

    @property
    def sky_up(self) -> np.ndarray:
        """The up direction of the sky pixels."""
        return self.plane_normal if self.up is None else self.up


def photo_regions(shading, valid, receiver=None, image=None, usable=None):
    """The sunlit regions (:func:`~sunlit.lighting.sun.regions.sunlit_mask` on ``receiver``) with, when the
    photo is given, its clipped and near-black pixels out of the threshold and the ratios, and the "lit"
    patches its edges show to be a material's dropped
    (:func:`~sunlit.lighting.sun.regions.drop_material_patches`).

    Parameters
    ----------
    shading : (H, W, 3); valid : (H, W) bool; receiver : (H, W) bool, optional
    image : (H, W, 3) linear photo, optional (of the shading's resolution)
    usable : (H, W, 3) bool, optional
        Default :func:`~sunlit.colour.channel_mask` of an 8-bit photo.

    Returns
    -------
    SunlitRegions or None
    """
    if image is not None and usable is None:
        usable = channel_mask(image)
    regions = sunlit_mask(shading, valid, region=receiver, usable=None if usable is None else usable.all(axis=2))
    if regions is not None and image is not None:
        regions = drop_material_patches(regions, image, usable)[0]
    return regions


def gather_evidence(camera, depth, normal, shading, plane_normal, envmap=None, receiver=None, point=None,
                    plane_offset: float | None = None, min_score: float = 0.3, regions=None, sky=None,
                    up=None, image=None, usable=None) -> SunEvidence:
    """The evidence of one estimate: the sunlit regions, the shadow edges and the walls in view.

    Parameters
    ----------
    camera : Camera
    depth : (H, W) z-depth; normal : (H, W, 3); shading : (H, W, 3)
    plane_normal : (3,) the receiving plane's normal
    envmap : equirect envmap, optional
    receiver : (H, W) bool, optional; the plane's pixels (the threshold is chosen there)
    point : (3,), optional; where the estimate looks
    plane_offset : float, optional
        The receiving plane ``plane_normal . X = plane_offset``; default: the median over ``receiver``'s
        pixels, else ``plane_normal . point``.
    min_score : float
        The visibility search's least score.
    regions : SunlitRegions, optional
        The sunlit regions when the caller has them (they are :func:`~sunlit.lighting.sun.regions.sunlit_mask`
        of these arrays on ``receiver``).
    sky, up : optional
        The photo's sky pixels and the up they were taken with (the outdoor sky estimators).
    image : (H, W, 3) linear photo, optional
        Of the depth map's resolution: its clipped and near-black pixels are left out of the sunlit
        regions' threshold and of every ratio and fit (:func:`~sunlit.colour.ratio_mask`), and the
        "lit" patches and shadow edges it shows to be material edges are dropped (:func:`photo_regions`,
        :func:`~sunlit.lighting.sun.shadow_edges.shadow_edges`).
    usable : (H, W, 3) bool, optional
        Where the photo's channels can be measured; default :func:`~sunlit.lighting.sun.response.channel_mask`
        of an 8-bit photo.

    Returns
    -------
    SunEvidence
    """
    n_o = normalize(plane_normal)
    d = np.asarray(depth, np.float32)
    notes = []
    if image is not None and np.shape(image)[:2] != d.shape:
        image = None
    if image is not None and usable is None:
        usable = channel_mask(image)
    if regions is None:
        regions = photo_regions(shading, valid_geometry(d, normal), receiver, image, usable)
    if regions is None:
        notes.append("no sunlit region found in the shading")
    edges, walls = [], []
    if regions is not None:
        walls = wall_normals(normal, valid_geometry(d, normal), n_o)
        edges = mark_wall_parallel(shadow_edges(regions, camera, d, normal, image=image, usable=usable), walls)
    if plane_offset is None and receiver is not None and receiver.any():
        rows, cols = np.nonzero(receiver)
        pts = camera.unproject(np.stack([cols + 0.5, rows + 0.5], axis=1), d[rows, cols])
        plane_offset = float(np.median(pts @ n_o))
    elif plane_offset is None and point is not None:
        plane_offset = float(np.asarray(point) @ n_o)
    return SunEvidence(camera, d, normal, shading, n_o, envmap, receiver, point, plane_offset, min_score, regions,
                       tuple(edges), tuple(walls), tuple(notes), sky, up)


__all__ = ["SunEvidence", "gather_evidence", "photo_regions"]
