"""Files bundled with sunlit (see CREDITS.md): the Stanford bunny (low
resolution, +Y up) and Blender's Suzanne, used by ``sunlit demo``, the
benchmark generator and the tests."""
from __future__ import annotations

from importlib import resources
from pathlib import Path

#: The bundled meshes by short name.
MESHES = {"bunny": "bunny_lowres.ply", "suzanne": "suzanne.obj"}


def data_path(name: str) -> Path:
    """The path of a bundled file (e.g. ``"bunny_lowres.ply"``)."""
    return Path(resources.files("sunlit") / "data" / name)


def bundled_mesh(name: str = "bunny") -> Path:
    """The path of a bundled mesh by short name ("bunny", "suzanne")."""
    return data_path(MESHES[name])


__all__ = ["MESHES", "bundled_mesh", "data_path"]
