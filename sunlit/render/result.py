"""What a render returns: the linear passes compositing needs (no Blender here)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class RenderResult:
    """Linear float32 passes, H x W (x C), row 0 at the top.

    combined       : H x W x 4, premultiplied RGBA of the virtual object (the
                     proxy plane is a shadow catcher, so it is transparent here)
    shadow_catcher : H x W x 3, the ratio plane-with-object / plane-without
                     (1 where the object changes nothing)
    alpha          : H x W, object coverage (antialiased)
    object_depth_z : H x W, z-depth of the object (inf where there is none)
    """

    combined: np.ndarray
    shadow_catcher: np.ndarray
    alpha: np.ndarray
    object_depth_z: np.ndarray
    extra: dict = field(default_factory=dict)     # any further named passes
    timings: dict = field(default_factory=dict)
    path_traced_renders: int = 1
    device: str = "cpu"                           # where Cycles ran ("cpu", "gpu (OPTIX: ...)")
