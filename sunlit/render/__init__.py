"""Rendering with Blender Cycles. The package ``sunlit.render.cycles`` (and
``sunlit.render.physics``) are the only modules in sunlit that import ``bpy``;
everything here loads them lazily so the rest of the package works (and
reports a clear error) without it.

The package itself is callable: ``sunlit.render(scene)`` is
:func:`render_scene` (the facade name of ``sunlit/__init__.py``).
"""
from __future__ import annotations

import contextlib
import sys
import types

from sunlit.errors import MissingDependencyError
from sunlit.render.result import RenderResult


@contextlib.contextmanager
def _needs_blender():
    """Imports in the block that fail for want of ``bpy`` (missing, or broken by numpy 2) say how to install it."""
    try:
        yield
    except ImportError as exc:
        raise MissingDependencyError(
            f"Blender's Python module could not be imported ({exc}); "
            "install it with: pip install 'bpy==5.0.1' 'numpy==1.26.*'") from exc


def render_scene(scene, **kwargs) -> RenderResult:
    """Render a :class:`sunlit.scene.Scene` with Cycles, path-tracing once
    (keywords: ``progress``, ``light_groups``; see ``cycles.scene.render_scene``)."""
    with _needs_blender():
        from sunlit.render.cycles.scene import render_scene as render
    return render(scene, **kwargs)


def bake_sky(sky, **kwargs):
    """A :class:`sunlit.scene.PhysicalSky` as a SPEC equirect envmap array (``cycles.physical_sky.bake_sky``)."""
    with _needs_blender():
        from sunlit.render.cycles.physical_sky import bake_sky as bake
    return bake(sky, **kwargs)


def mesh_bounds(path):
    """(bbox_min, bbox_max, n_vertices) of a mesh file in its own frame."""
    with _needs_blender():
        from sunlit.render.cycles.meshes import mesh_bounds as bounds
    return bounds(path)


def mesh_stats(path) -> dict:
    """What Blender's importer makes of a mesh file (what is rendered): vertices, triangles,
    bounds in its own frame (``cycles.meshes.mesh_stats``)."""
    with _needs_blender():
        from sunlit.render.cycles.meshes import mesh_stats as stats
    return stats(path)


def save_blend(scene, path, **kwargs) -> None:
    """The scene as a .blend for Blender 5 that renders to the composite (``cycles.blend.save_blend``)."""
    with _needs_blender():
        from sunlit.render.cycles.blend import save_blend as save
    save(scene, path, **kwargs)


def render_blend(path, output) -> None:
    """Render a .blend with its own settings and compositor to ``output`` (``cycles.blend.render_blend``)."""
    with _needs_blender():
        from sunlit.render.cycles.blend import render_blend as render
    render(path, output)


def render_blend_overview(path, output, **kwargs) -> dict:
    """A .blend of ``save_blend`` seen from a second camera, its Z-up world drawn as a diagram
    (``cycles.blend.render_blend_overview``)."""
    with _needs_blender():
        from sunlit.render.cycles.blend import render_blend_overview as render
    return render(path, output, **kwargs)


def save_open_scene(path) -> None:
    """The scene open in Blender now, saved as a .blend unchanged (``cycles.blend.save_open_scene``)."""
    with _needs_blender():
        from sunlit.render.cycles.blend import save_open_scene as save
    save(path)


def on_samples(callback):
    """Context manager: ``callback(done, total)`` hears the samples of every render in it."""
    with _needs_blender():
        from sunlit.render.cycles.session import on_samples as listen
    return listen(callback)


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

__all__ = ["RenderResult", "bake_sky", "mesh_bounds", "mesh_stats", "on_samples", "render_blend",
           "render_blend_overview", "render_scene", "save_blend", "save_open_scene", "settle_objects"]
