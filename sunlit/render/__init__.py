"""Rendering with Blender Cycles. ``sunlit.render.cycles`` is the only module in
sunlit that imports ``bpy``; everything here loads it lazily so the rest of the
package works (and reports a clear error) without it.

The package itself is callable: ``sunlit.render(scene)`` is
:func:`render_scene` (the facade name of ``sunlit/__init__.py``).
"""
from __future__ import annotations

import sys
import types

from sunlit.errors import MissingDependencyError
from sunlit.render.result import RenderResult


def _cycles():
    try:
        from sunlit.render import cycles
    except ImportError as exc:  # bpy missing or broken (e.g. numpy 2)
        raise MissingDependencyError(
            f"Blender's Python module could not be imported ({exc}); "
            "install it with: pip install 'bpy==5.0.1' 'numpy==1.26.*'") from exc
    return cycles


def render_scene(scene, **kwargs) -> RenderResult:
    """Render a :class:`sunlit.scene.Scene` with Cycles, path-tracing once
    (keywords: ``progress``, ``light_groups``; see ``cycles.render_scene``)."""
    return _cycles().render_scene(scene, **kwargs)


def bake_sky(sky, **kwargs):
    """A :class:`sunlit.scene.PhysicalSky` as a SPEC equirect envmap array (``cycles.bake_sky``)."""
    return _cycles().bake_sky(sky, **kwargs)


def mesh_bounds(path):
    """(bbox_min, bbox_max, n_vertices) of a mesh file in its own frame."""
    return _cycles().mesh_bounds(path)


def save_blend(scene, path, **kwargs) -> None:
    """The scene as a .blend for Blender 5 that renders to the composite (``cycles.save_blend``)."""
    _cycles().save_blend(scene, path, **kwargs)


def render_blend(path, output) -> None:
    """Render a .blend with its own settings and compositor to ``output`` (``cycles.render_blend``)."""
    _cycles().render_blend(path, output)


def on_samples(callback):
    """Context manager: ``callback(done, total)`` hears the samples of every render in it."""
    return _cycles().on_samples(callback)


def settle_objects(support, bodies, **kwargs):
    """Rigid-body drop of ``bodies`` onto ``support`` (see ``sunlit.render.physics``)."""
    try:
        from sunlit.render import physics
    except ImportError as exc:
        raise MissingDependencyError(f"Blender's Python module could not be imported ({exc})") from exc
    return physics.settle_objects(support, bodies, **kwargs)


class _RenderPackage(types.ModuleType):
    """``sunlit.render(scene, **kw)`` == ``sunlit.render.render_scene(scene, **kw)``."""

    def __call__(self, scene, **kwargs) -> RenderResult:
        return render_scene(scene, **kwargs)


sys.modules[__name__].__class__ = _RenderPackage

__all__ = ["RenderResult", "bake_sky", "mesh_bounds", "on_samples", "render_blend", "render_scene", "save_blend",
           "settle_objects"]
