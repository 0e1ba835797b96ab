"""Input/output: sRGB LDR images, OpenEXR, Radiance HDR, scene folders, atomic writes.

Everything read is linear float32 ``H x W x C`` with row 0 at the top (SPEC);
every reading problem raises :class:`sunlit.errors.InputFileError` naming the
file; every write is atomic.
"""
from sunlit.io.atomic import atomic_output, atomic_write_json, atomic_write_text
from sunlit.io.images import (
                              check_finite,
                              read_exr,
                              read_exr_channels,
                              read_hdr,
                              read_image,
                              read_ldr,
                              read_ldr_rgba,
                              read_mask,
                              write_exr,
                              write_hdr,
                              write_image,
                              write_ldr,
                              write_mask_png,
)
from sunlit.io.scene_folder import SceneFolder, load_scene_folder, write_scene_folder

__all__ = [
    "atomic_output", "atomic_write_json", "atomic_write_text",
    "check_finite",
    "read_exr", "read_exr_channels", "read_hdr", "read_image", "read_ldr", "read_ldr_rgba",
    "read_mask", "write_exr", "write_hdr", "write_image", "write_ldr", "write_mask_png",
    "SceneFolder", "load_scene_folder", "write_scene_folder",
]
