"""Checking a mesh file before the renderer imports it.

Blender's importers read ``nan`` and ``inf`` coordinates of text formats as
0 (OBJ, ASCII PLY) without a word, and a file can hold points but no faces;
an object made of either renders as garbage or nothing. :func:`check_mesh_file`
refuses both with one message naming the file: it reads the vertex
coordinates of OBJ, PLY (ASCII and binary) and STL (ASCII and binary)
itself; glTF/GLB are checked after import (the renderer checks every
imported vertex and face as well).

:func:`check_mesh_references` checks the other files a mesh names (glTF/GLB
buffer and image URIs, OBJ ``mtllib`` files and the MTL texture maps) before
the renderer opens them: each must be a relative path that stays under a given
folder (no absolute path, URL or ``..`` out of it, no symbolic link out), or,
for a file that must be self-contained (an upload), glTF may name none at all.
"""
from __future__ import annotations

import json
import os
import re
import struct
import urllib.parse
from pathlib import Path

import numpy as np

from sunlit.errors import InputFileError
from sunlit.io.files import check_input_file

MESH_EXTENSIONS = (".obj", ".ply", ".stl", ".gltf", ".glb")
MAX_MESH_BYTES = 2 << 30
_SUSPECT = re.compile(rb"nan|inf|[eE]\+?[3-9]\d\d", re.IGNORECASE)
_PLY_TYPES = {"char": "i1", "uchar": "u1", "short": "i2", "ushort": "u2", "int": "i4", "uint": "u4",
              "float": "f4", "double": "f8", "int8": "i1", "uint8": "u1", "int16": "i2", "uint16": "u2",
              "int32": "i4", "uint32": "u4", "float32": "f4", "float64": "f8"}


def _bad(path, flag, what):
    label = f"{flag} {path}" if flag else str(path)
    return InputFileError(f"{label}: {what}; re-export the mesh")


def _check_coordinates(xyz, path, flag):
    xyz = np.asarray(xyz, np.float64)
    if xyz.size and not np.all(np.isfinite(xyz)):
        n = int(np.count_nonzero(~np.isfinite(xyz).all(axis=-1)))
        raise _bad(path, flag, f"has {n} vertices with NaN/inf coordinates")


def _obj(data: bytes, path, flag):
    faces = re.search(rb"^\s*f\s", data, re.MULTILINE) is not None
    if not faces:
        raise _bad(path, flag, "has no faces (a point cloud?); sunlit inserts surface meshes")
    if _SUSPECT.search(data):
        rows = [ln.split()[1:4] for ln in data.splitlines() if ln.lstrip().startswith(b"v ")]
        try:
            _check_coordinates([[float(v) for v in r] for r in rows if len(r) == 3], path, flag)
        except ValueError:
            raise _bad(path, flag, "has a vertex line that is not three numbers") from None


def _ply(data: bytes, path, flag):
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise _bad(path, flag, "is not a PLY file (no 'ply' header)")
    header = data[:end].decode("ascii", "replace").splitlines()
    newline = data.find(b"\n", end)
    if newline < 0:
        raise _bad(path, flag, "ends at its header (no vertices or faces follow); the file is cut short")
    body = data[newline + 1:]
    fmt, elements = None, []
    for ln in header:
        t = ln.split()
        if t[:1] == ["format"] and len(t) > 1:
            fmt = t[1]
        elif t[:1] == ["element"] and len(t) == 3:
            elements.append([t[1], int(t[2]) if t[2].isdigit() else -1, []])
        elif t[:1] == ["property"] and elements:
            elements[-1][2].append(t[1:])
    counts = {e[0]: e[1] for e in elements}
    if counts.get("face", 0) <= 0 and counts.get("tristrips", 0) <= 0:
        raise _bad(path, flag, "has no faces (a point cloud?); sunlit inserts surface meshes")
    if not elements or elements[0][0] != "vertex" or elements[0][1] < 0:
        return                                  # unusual layouts: left to the importer's checks
    n, props = elements[0][1], elements[0][2]
    names = [p[-1] for p in props]
    if any(p[0] == "list" for p in props) or not all(k in names for k in "xyz"):
        return
    cols = [names.index(k) for k in "xyz"]
    if fmt == "ascii":
        if not _SUSPECT.search(body):
            return
        rows = body.split(b"\n", n)[:n]
        try:
            _check_coordinates([[float(r.split()[c]) for c in cols] for r in rows], path, flag)
        except (ValueError, IndexError):
            raise _bad(path, flag, "has vertex rows that do not match its header") from None
    elif fmt in ("binary_little_endian", "binary_big_endian"):
        order = "<" if fmt == "binary_little_endian" else ">"
        try:
            dt = np.dtype([(nm, order + _PLY_TYPES[p[0]]) for nm, p in zip(names, props)])
        except (KeyError, TypeError):
            return
        if len(body) < n * dt.itemsize:
            raise _bad(path, flag, f"is truncated ({n} vertices in the header, fewer in the file)")
        v = np.frombuffer(body, dt, count=n)
        _check_coordinates(np.stack([v["x"], v["y"], v["z"]], axis=1), path, flag)


def _stl(data: bytes, path, flag):
    if data[:5].lower() == b"solid" and b"facet" in data[:1024].lower():
        verts = re.findall(rb"vertex\s+(\S+)\s+(\S+)\s+(\S+)", data)
        if not verts:
            raise _bad(path, flag, "has no faces")
        try:
            _check_coordinates([[float(x) for x in v] for v in verts], path, flag)
        except ValueError:
            raise _bad(path, flag, "has a vertex line that is not three numbers") from None
        return
    if len(data) < 84:
        raise _bad(path, flag, "is not an STL file (shorter than its header)")
    n = int(np.frombuffer(data[80:84], "<u4")[0])
    if n == 0:
        raise _bad(path, flag, "has no faces")
    if len(data) < 84 + 50 * n:
        raise _bad(path, flag, f"is truncated ({n} triangles in the header, fewer in the file)")
    tri = np.frombuffer(data[84:84 + 50 * n], np.dtype([("n", "<f4", 3), ("v", "<f4", 9), ("a", "<u2")]))
    _check_coordinates(tri["v"].reshape(-1, 3), path, flag)


def check_mesh_file(path, flag: str | None = "--object") -> Path:
    """``path`` after checking it is a mesh file sunlit can insert: a known
    extension, a regular file, faces, finite coordinates (OBJ, PLY, STL)."""
    path = Path(path)
    label = f"{flag} {path}" if flag else str(path)
    if path.suffix.lower() not in MESH_EXTENSIONS:
        raise InputFileError(f"{label}: unsupported mesh format {path.suffix.lower()!r}; use one of "
                             f"{', '.join(MESH_EXTENSIONS)}")
    check_input_file(path, "mesh file", max_bytes=MAX_MESH_BYTES, flag=flag)
    ext = path.suffix.lower()
    if ext in (".gltf", ".glb"):
        return path
    data = path.read_bytes()
    if not data.strip():
        raise _bad(path, flag, "is empty")
    {".obj": _obj, ".ply": _ply, ".stl": _stl}[ext](data, path, flag)
    return path


# ---------------------------------------------------------------------------
# The files a mesh names
# ---------------------------------------------------------------------------

_MTLLIB = re.compile(rb"^[ \t]*mtllib[ \t]+(.+?)[ \t]*$", re.MULTILINE)
#: MTL statements naming an image (Wavefront's map_* family and the older names), in an MTL or an OBJ.
_MTL_MAPS = re.compile(rb"^[ \t]*(?:map_\w+|bump|disp|decal|refl|norm)[ \t]+(.+?)[ \t]*$",
                       re.MULTILINE | re.IGNORECASE)
_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")           # a URL, or a drive letter (C:)


#: Largest glTF JSON (a .gltf, or a .glb's JSON chunk) and MTL file read for their references.
MAX_REFERENCES_BYTES = 64 << 20


def _gltf_json(path, flag) -> object:
    """The JSON of a .gltf, or of a .glb's first chunk (glTF 2.0, section "Binary glTF Layout"):
    read alone, not the buffers after it."""
    with open(path, "rb") as f:
        head = f.read(20)
        if head[:4] == b"glTF":
            if len(head) < 20:
                raise _bad(path, flag, "is a truncated GLB (no JSON chunk)")
            size, kind = struct.unpack_from("<I4s", head, 12)
            if kind != b"JSON" or size > MAX_REFERENCES_BYTES:
                raise _bad(path, flag, "is not a GLB file sunlit reads (its first chunk is not JSON, or too large)")
            data = f.read(size)
        else:
            data = head + f.read(MAX_REFERENCES_BYTES)
    if len(data) > MAX_REFERENCES_BYTES:
        raise _bad(path, flag, f"holds more than {MAX_REFERENCES_BYTES >> 20} MB of glTF JSON")
    try:
        return json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise _bad(path, flag, "is not valid glTF JSON") from None


def _uris(tree) -> list[str]:
    """Every string "uri" in a glTF JSON tree (buffers, images, and any extension's), depth-first."""
    out, todo = [], [tree]
    while todo:
        node = todo.pop()
        if isinstance(node, dict):
            out.extend(v for k, v in node.items() if k == "uri" and isinstance(v, str))
            todo.extend(v for k, v in node.items() if k != "uri")
        elif isinstance(node, list):
            todo.extend(node)
    return out


def _names(line: bytes) -> list[str]:
    """The readings of the path an OBJ/MTL statement names: the rest of its line, then each
    word (options, several files, names with spaces: every reading is checked)."""
    text = line.decode("utf-8", "replace")
    return [text, *text.split()]


def _references(path: Path, kind: str, flag) -> list[tuple[str, str]]:
    """(what, reference) for every file one file names: ``kind`` "gltf" (its URIs but
    ``data:`` ones, which embed their bytes), "obj" (``mtllib`` and any map statement)
    or "mtl" (its texture maps)."""
    if kind == "gltf":
        return [("a file", uri) for uri in _uris(_gltf_json(path, flag)) if not uri.startswith("data:")]
    limit = MAX_MESH_BYTES if kind == "obj" else MAX_REFERENCES_BYTES
    data = check_input_file(path, "mesh file" if kind == "obj" else "material library", max_bytes=limit).read_bytes()
    refs = [("a texture", n) for m in _MTL_MAPS.finditer(data) for n in _names(m.group(1))]
    if kind == "obj":
        refs += [("a material library", n) for m in _MTLLIB.finditer(data) for n in _names(m.group(1))]
    return refs


def _option_word(word: str) -> bool:
    """An MTL option or its number (``-s 1 1 1``), not a file name."""
    try:
        float(word)
    except ValueError:
        return word.startswith("-")
    return True


def reference_outside(ref: str, base, inside) -> bool:
    """Whether a mesh's reference ``ref`` (relative to the folder ``base``) may name a
    file outside the folder ``inside``: empty, a URL (or a drive letter), an absolute
    path, or one that resolves (``..``, symbolic links) out of ``inside``, read as
    written and percent-decoded (glTF URIs are). Decided from the name and the links
    under ``inside``, so the answer says nothing of what exists outside."""
    for r in {ref, urllib.parse.unquote(ref)}:
        r = r.replace("\\", "/")
        if not r.strip() or "\x00" in r or _SCHEME.match(r) or r.startswith(("/", "~")):
            return True
        try:
            if not (Path(base) / r).resolve().is_relative_to(Path(inside).resolve()):
                return True
        except (OSError, RuntimeError, ValueError):
            return True
    return False


def check_mesh_references(path, inside, embedded: bool = False, flag: str | None = None,
                          where: str = "the mesh's folder") -> Path:
    """``path`` after checking every file it names before the renderer opens any: glTF/GLB
    buffer and image URIs, an OBJ's ``mtllib`` files and the texture maps of those
    that are there (read only once their name passed), each under the folder ``inside``
    (:func:`reference_outside`). ``embedded``: a glTF/GLB must name no file at all (its
    buffers and images in the GLB or in ``data:`` URIs). One message per refusal, the
    same whether the named file exists or not."""
    path = check_input_file(path, "mesh file", max_bytes=MAX_MESH_BYTES, flag=flag)
    label = f"{flag} {path}" if flag else str(path)
    ext = path.suffix.lower()
    kind = {".gltf": "gltf", ".glb": "gltf", ".obj": "obj", ".mtl": "mtl"}.get(ext)
    todo, seen = ([(path, kind)] if kind else []), {path.resolve()}
    while todo:
        here, kind = todo.pop()
        for what, ref in _references(here, kind, flag):
            shown = repr(ref if len(ref) <= 80 else ref[:77] + "...")
            if embedded and kind == "gltf":
                raise InputFileError(f"{label}: names {what} {shown} outside it; upload a .glb with its buffers "
                                     "and textures embedded (Blender: File > Export > glTF Binary)")
            if reference_outside(ref, here.parent, inside):
                raise InputFileError(f"{label}: names {what} {shown} outside {where} (an absolute path, a URL "
                                     f"or a path out of it); copy the file under {where}, named relative to the mesh")
            named = here.parent / ref
            if os.path.lexists(named) and not named.is_file() and not _option_word(ref):   # a FIFO hangs an importer
                raise InputFileError(f"{label}: names {what} {shown} that is not a regular file (a folder, FIFO "
                                     "or device); name the file itself")
            if what == "a material library" and named.is_file() and named.resolve() not in seen and len(seen) < 64:
                seen.add(named.resolve())
                todo.append((named, "mtl"))
    return path


def referenced_files(path, limit: int = 256) -> list[Path]:
    """The files a mesh names that are there, each once (glTF/GLB buffers and images, an OBJ's
    ``mtllib`` files and the texture maps of those): what an importer reads besides ``path``
    (the run record hashes them). Names that are not files, or that cannot be read, are left out."""
    path = Path(path)
    kind = {".gltf": "gltf", ".glb": "gltf", ".obj": "obj", ".mtl": "mtl"}.get(path.suffix.lower())
    todo, seen, out = ([(path, kind)] if kind else []), {path.resolve()}, []
    while todo and len(out) < limit:
        here, kind = todo.pop()
        try:
            refs = _references(here, kind, None)
        except (InputFileError, OSError):
            continue
        for _, ref in refs:
            named = here.parent / urllib.parse.unquote(ref) if kind == "gltf" else here.parent / ref
            try:
                if _option_word(ref) or not named.is_file() or named.resolve() in seen:
                    continue
            except (OSError, ValueError):
                continue
            seen.add(named.resolve())
            out.append(named)
            if named.suffix.lower() == ".mtl":
                todo.append((named, "mtl"))
    return out[:limit]


def write_ply_points(path, xyz, rgb, normals):
    """A binary little-endian PLY of points: float32 ``x y z``, ``nx ny nz`` and uchar ``red green blue``."""
    P, N = np.asarray(xyz, np.float64).reshape(-1, 3), np.asarray(normals, np.float64).reshape(-1, 3)
    C = np.asarray(rgb, np.uint8).reshape(-1, 3)
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(P)}\n"
            "property float x\nproperty float y\nproperty float z\n"
            "property float nx\nproperty float ny\nproperty float nz\n"
            "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n")
    rows = np.zeros(len(P), dtype=[("p", "<f4", 3), ("n", "<f4", 3), ("c", "u1", 3)])
    rows["p"], rows["n"], rows["c"] = P, N, C
    with open(path, "wb") as f:
        f.write(head.encode("ascii"))
        f.write(rows.tobytes())


__all__ = ["write_ply_points", "MESH_EXTENSIONS", "check_mesh_file", "check_mesh_references", "reference_outside",
           "referenced_files"]
