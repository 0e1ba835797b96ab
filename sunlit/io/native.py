"""Calling native readers quietly: what libpng, libjpeg, OpenCV, OpenEXR, RPly
or Open3D print on the process's own stdout / stderr (file descriptors 1 and 2,
below Python's ``sys.stdout``) is captured while they run, so that the user
sees sunlit's one-line message and nothing of theirs; the text is handed
back for the callers that read it (libjpeg reports damaged data only there).
"""
from __future__ import annotations

import contextlib
import os
import sys
import tempfile


@contextlib.contextmanager
def captured_native_output(stdout: bool = True):
    """The C-level stderr (and stdout, unless ``stdout=False``) of the block, as a
    list holding their text once the block ends."""
    fds = (1, 2) if stdout else (2,)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(fd) for fd in fds]
    out: list[str] = []
    with tempfile.TemporaryFile() as sink:
        for fd in fds:
            os.dup2(sink.fileno(), fd)
        try:
            yield out
        finally:
            for fd, keep in zip(fds, saved):
                os.dup2(keep, fd)
                os.close(keep)
            sink.seek(0)
            out.append(sink.read(1 << 20).decode("utf-8", "replace"))


__all__ = ["captured_native_output"]
