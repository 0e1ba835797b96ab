"""The studio's web server: a FastAPI app over the library (no step of its own).

Why FastAPI + plain HTML/JS: FastAPI (Starlette) is a maintained, typed
standard stack with a test client that needs no network; the page is one
HTML file and one script of ~500 lines with no build step and nothing fetched
from the internet (the machines that run sunlit often have none), drawing the
overlays in SVG in the photo's own pixel coordinates.

Security (it is a server; every rule has its test in tests/studio/test_security.py and,
in the real browser, tests/studio/test_browser_security.py):
- it binds to 127.0.0.1 unless ``--host`` says otherwise (then it warns);
- every request passes :class:`~sunlit.studio.guard.Guard` first: a Host of this
  studio (DNS rebinding, 400), no other site's request (``Sec-Fetch-Site``, 403),
  and a state-changing request only from its own page (``Origin`` and the token of
  this run that the index page holds, ``X-Sunlit-Token``; 403 before its body is
  read), bodies limited while they stream (413), failures one line;
- paths the browser names are resolved under the folder the studio was
  started on (``root``): absolute paths elsewhere, ``..`` and symlinks that
  lead out are refused (403), and so is a scene folder with a member that leads
  out (:mod:`sunlit.studio.files`); listings and served files are checked alike;
- a mesh's references (glTF URIs, OBJ ``mtllib`` and MTL maps) must stay under
  the root, an uploaded glTF must embed them (``sunlit.io.meshes.check_mesh_references``);
- uploads are limited in size (413, while the body streams) and checked by their
  content, not their name (415): images by their signature, the size their header
  declares (413 over ``max_pixels``, before any decoding) and by decoding, meshes by
  their signature and by sunlit's mesh checks, an fSpy project by fSpy's layout and
  camera and the photo it embeds as a photo is (opened by path alike); they are stored under names the
  server makes, and a refused one leaves nothing;
- no shell command is built from input (renders run in-process, in a worker);
- one render at a time, in a queue of at most ``MAX_QUEUED`` waiting (429 beyond)
  (:class:`~sunlit.studio.worker.RenderQueue`);
- an unknown or malformed request gets a 4xx with a one-line message, an
  unexpected failure a 500 with one line: never a traceback.
"""
from __future__ import annotations

import base64
import binascii
import collections
import io
import logging
import os
import secrets
import shutil
import threading
from pathlib import Path

from fastapi import FastAPI, Request, UploadFile
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse
from pydantic import BaseModel, Field, create_model
from starlette.exceptions import HTTPException as StarletteHTTPException

from sunlit.data import bundled_mesh
from sunlit.errors import InputFileError, SunlitError
from sunlit.options.insert import HEIGHT
from sunlit.studio.files import (
    DEFAULT_MAX_PIXELS,
    StudioError,
    check_fspy,
    check_fspy_file,
    check_image_file,
    check_members,
    check_pixels,
    inside,
    resolve_under,
    sniff,
)
from sunlit.studio.guard import SMALL_BODY, Guard, new_token
from sunlit.studio.session import (
    DRAWINGS,
    STUDIO_OPTIONS,
    Placement,
    Session,
    build_request,
    command_line,
    open_session,
    studio_name,
    sun_from_user_lines,
)
from sunlit.studio.worker import QueueFull, RenderQueue

log = logging.getLogger(__name__)

STATIC = Path(__file__).parent / "static"
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".exr", ".hdr", ".tif", ".tiff")
MESH_SUFFIXES = (".ply", ".obj", ".stl", ".glb", ".gltf")
#: An fSpy project: a photo and the camera matched in fSpy (:mod:`sunlit.io.fspy`).
FSPY = ".fspy"
DEFAULT_MAX_UPLOAD = 64 * 2**20
#: The most files the uploads folder holds (a full one refuses more, 429).
MAX_UPLOADS = 256


# ---------------------------------------------------------------------------
# Paths and uploads
# ---------------------------------------------------------------------------


def check_upload(path: Path, suffix: str) -> None:
    """Decode what was uploaded: a picture must read as one, a mesh pass sunlit's checks
    and name no file outside itself (a glTF's buffers and images embedded)."""
    if suffix in IMAGE_SUFFIXES:
        from sunlit.io.images import read_image
        read_image(path, max_size=64)
    elif suffix == FSPY:                      # the photo it embeds, decoded as a photo upload is
        from sunlit.io.fspy import parse_fspy
        _, image = parse_fspy(path.read_bytes(), path)
        photo = path.with_name(f"{path.name}{sniff(image[:65536], len(image))}")
        try:
            photo.write_bytes(image)
            check_upload(photo, photo.suffix)
        finally:
            photo.unlink(missing_ok=True)
    else:
        from sunlit.io.meshes import check_mesh_file, check_mesh_references
        check_mesh_file(path, flag=None)
        check_mesh_references(path, path.parent, embedded=True, where="the upload")


# ---------------------------------------------------------------------------
# Request bodies
# ---------------------------------------------------------------------------


class OpenBody(BaseModel):
    path: str


def _json_field(o):
    """A pydantic field for an option of :data:`~sunlit.studio.session.STUDIO_OPTIONS` (its values are
    checked when the request is made, with the command line's messages)."""
    if o.kind == "numbers":
        return (list[float] if o.required else list[float] | None,
                Field(default=... if o.required else o.default, min_length=o.count, max_length=o.count))
    kind = {"lines": list[list[float]], "float": float, "int": int}.get(o.kind, str)
    if o is HEIGHT:                                   # the page's default object height
        return kind, 0.3
    return (kind, ...) if o.required else (kind | None if o.default is None else kind, o.default)


#: ``/api/preview`` and ``/api/render``: the session, the mesh ("bunny", "suzanne" or a path under the
#: root), the method, the drawings (kind -> file name of an uploaded drawing of this session), the .blend
#: switch and the options of :data:`~sunlit.studio.session.STUDIO_OPTIONS` by their flags' names.
InsertBody = create_model("InsertBody", session=(str, ...), mesh=(str, "bunny"), method=(str, "projective"),
                          drawings=(dict[str, str], {}), blend=(bool, False),
                          **{studio_name(o): _json_field(o) for o in STUDIO_OPTIONS})


class SunBody(BaseModel):
    session: str
    lines: list[list[float]]
    at: list[float] | None = Field(default=None, min_length=2, max_length=2)
    method: str = "projective"
    wall_lines: list[list[float]] | None = None


class DrawingBody(BaseModel):
    session: str
    kind: str
    png: str                                 # data URL or base64 of a PNG the photo's size


DRAWING_KINDS = DRAWINGS


# ---------------------------------------------------------------------------
# The app
# ---------------------------------------------------------------------------


class Studio:
    """The server's state: the root folder, the output folder, the opened sessions,
    the render queue; the address it is served at (``host``, ``port``: the Host
    values it answers), the token of this run its page sends back, and the limits
    (``max_upload`` bytes, ``max_pixels`` an image may declare)."""

    def __init__(self, root: Path, out: Path | None = None, queue: RenderQueue | None = None,
                 max_upload: int = DEFAULT_MAX_UPLOAD, host: str = "127.0.0.1", port: int | None = None,
                 max_pixels: int = DEFAULT_MAX_PIXELS):
        self.root = Path(root).resolve()
        self.out = Path(out).resolve() if out is not None else self.root / "sunlit-studio"
        self.out.mkdir(parents=True, exist_ok=True)
        self.uploads = self.out / "uploads"
        self.queue = queue if queue is not None else RenderQueue()
        self.max_upload = max_upload
        self.max_pixels = max_pixels
        self.host, self.port = host, port
        self.token = new_token()
        self.refused: collections.Counter = collections.Counter()   # the guard's refusals, by status
        self.sessions: dict[str, Session] = {}
        self._lock = threading.Lock()
        self.initial: str | None = None      # the photo or folder given on the command line

    def body_limit(self, path: str) -> int:
        """The most bytes a request to ``path`` may carry (the guard cuts the body there)."""
        if path == "/api/upload":
            return self.max_upload + (64 << 10)                  # the file and its multipart framing
        if path == "/api/drawing":
            return self.max_upload * 4 // 3 + (64 << 10)         # a PNG in base64
        return SMALL_BODY

    def session(self, sid: str) -> Session:
        s = self.sessions.get(sid)
        if s is None:
            raise StudioError(404, f"no open photo with id {sid!r}; open one first")
        return s

    def resolve(self, name: str) -> Path:
        """A path the browser names: under the root, or one of the uploads (where
        ``--out`` is outside the root)."""
        try:
            return resolve_under(self.root, name)
        except StudioError:
            if Path(name).is_absolute() and inside(Path(name), self.uploads) and self.uploads.is_dir():
                return resolve_under(self.uploads, name)
            raise

    def mesh(self, name: str) -> Path:
        """The mesh file ``name`` names, after checking the files it names in turn:
        under the root (an upload: none outside itself, a glTF's all embedded)."""
        from sunlit.io.meshes import check_mesh_references
        if name in ("bunny", "suzanne"):
            return bundled_mesh(name)
        p = self.resolve(name)
        if p.suffix.lower() not in MESH_SUFFIXES:
            raise StudioError(415, f"{name}: not a mesh ({', '.join(MESH_SUFFIXES)})")
        upload = p.is_relative_to(self.uploads)
        try:
            check_mesh_references(p, self.uploads if upload else self.root, embedded=upload, flag=None,
                                  where="the upload" if upload else "the studio's folder")
        except SunlitError as exc:
            raise StudioError(403, str(exc).replace(str(p), name)) from None
        return p

    def listing(self, depth: int = 3, limit: int = 500) -> dict:
        """Photos, scene folders and meshes under the root (``depth`` levels down, hidden
        files and folders and the studio's own output left out; a file or folder that
        leads out of the root, or a scene folder with such a member, is not listed)."""
        photos, scenes, meshes = [], [], []
        for top, dirs, names in os.walk(self.root):
            here = Path(top)
            rel = here.relative_to(self.root)
            dirs[:] = sorted(d for d in dirs if not d.startswith(".") and (here / d) != self.out
                             and len(rel.parts) < depth)
            if (here / "camera.json").is_file() and here != self.root:
                try:
                    check_members(here, self.root, str(rel))
                    scenes.append(str(rel))
                except StudioError:
                    pass
                dirs[:] = []
                continue
            for n in sorted(names):
                suffix = Path(n).suffix.lower()
                if n.startswith(".") or not inside(here / n, self.root):
                    continue
                if suffix in (".png", ".jpg", ".jpeg", FSPY):
                    photos.append(str(rel / n))
                elif suffix in MESH_SUFFIXES:
                    meshes.append(str(rel / n))
            if max(len(photos), len(meshes), len(scenes)) > limit:
                break
        if self.initial is not None and self.initial not in photos + scenes:   # the demo, under the output
            (scenes if (self.root / self.initial).is_dir() else photos).insert(0, self.initial)
        return {"root": str(self.root), "photos": photos[:limit], "scenes": scenes[:limit],
                "meshes": meshes[:limit], "bundled_meshes": ["bunny", "suzanne"], "initial": self.initial}

    def check_source(self, source: Path, name: str) -> tuple[bytes, str] | None:
        """What opening ``source`` reads is under the root and of a size the studio
        decodes: a photo's header, a scene folder's every member and its image's header,
        an fSpy project (:func:`~sunlit.studio.files.check_fspy`: then the photo it
        embeds, bytes and suffix, is returned)."""
        if not inside(source, self.root) and not inside(source, self.uploads):
            raise StudioError(415, f"{name}: not a regular file or folder (a FIFO, socket or device?)")
        if source.is_dir():
            check_members(source, self.root, name)
            from sunlit.io.scene_folder import IMAGE_FILES
            image = next((source / n for n in IMAGE_FILES if (source / n).is_file()), None)
            if image is not None:
                check_image_file(image, self.max_pixels, f"{name}/{image.name}")
        elif source.suffix.lower() == FSPY:
            return check_fspy_file(source, self.max_pixels, name)
        else:
            check_image_file(source, self.max_pixels, name)
        return None

    def open(self, name: str) -> Session:
        source = self.resolve(name)
        if source.is_file() and source.suffix.lower() not in (*IMAGE_SUFFIXES, FSPY):
            raise StudioError(415, f"{name}: not a photo ({', '.join(IMAGE_SUFFIXES)}), fSpy project ({FSPY}) "
                                   "or scene folder")
        embedded = self.check_source(source, name)
        s = open_session(source, self.out, embedded=embedded)
        with self._lock:
            self.sessions[s.id] = s
        return s

    def store_upload(self, src, filename: str) -> dict:
        """An upload (the binary file ``src``) checked and stored under a name the server
        makes: its type by content, an image's declared size (before decoding), then
        decoded (a mesh: sunlit's checks, nothing named outside itself). Anything refused
        leaves nothing in the uploads folder."""
        name = (filename or "upload")[:120]
        self.uploads.mkdir(parents=True, exist_ok=True)
        if sum(1 for _ in zip(self.uploads.iterdir(), range(MAX_UPLOADS))) >= MAX_UPLOADS:
            raise StudioError(429, f"the uploads folder {self.uploads} holds {MAX_UPLOADS} files; remove some")
        src.seek(0, io.SEEK_END)
        size = src.tell()
        src.seek(0)
        if size > self.max_upload:
            raise StudioError(413, f"upload larger than {self.max_upload // 2**20} MiB; "
                                   "put the file under the studio's folder and open it by path")
        suffix = sniff(src.read(65536), size)
        src.seek(0)
        if suffix is None:
            raise StudioError(415, f"{name}: not a picture (PNG, JPEG, EXR, HDR, TIFF), fSpy project or mesh "
                                   "(PLY, OBJ, STL, glTF/GLB) by its content")
        if suffix in IMAGE_SUFFIXES:
            check_pixels(src, suffix, self.max_pixels, name)
        elif suffix == FSPY:
            check_fspy(src.read(), self.max_pixels, name)
            src.seek(0)
        stem = f"upload-{secrets.token_hex(6)}"
        part = self.uploads / f".{stem}{suffix}"
        try:
            with open(part, "xb") as f:
                shutil.copyfileobj(src, f, 1 << 20)
            check_upload(part, suffix)
            dest = part.with_name(f"{stem}{suffix}")
            part.rename(dest)
        except SunlitError as exc:
            raise StudioError(415, f"{name}: {str(exc).replace(str(part), 'the upload')}") from None
        except StudioError:
            raise
        except Exception as exc:            # a decoder's own failure (a bomb it refuses, no memory): one line
            raise StudioError(415, f"{name}: cannot be decoded ({type(exc).__name__})") from None
        finally:
            part.unlink(missing_ok=True)
        kind = "photo" if suffix in (*IMAGE_SUFFIXES, FSPY) else "mesh"
        return {"path": str(dest.relative_to(self.root)) if dest.is_relative_to(self.root) else str(dest),
                "kind": kind, "name": name}

    def placement(self, body: InsertBody) -> tuple[Session, Placement]:
        s = self.session(body.session)
        drawings = {}
        for kind, fname in body.drawings.items():
            if kind not in DRAWING_KINDS:
                raise StudioError(400, f"unknown drawing {kind!r}; use one of {', '.join(DRAWING_KINDS)}")
            p = s.folder / Path(fname).name
            if not p.is_file() or not inside(p, s.folder):
                raise StudioError(404, f"drawing {fname!r} was not uploaded for this photo")
            drawings[kind] = p
        values = {studio_name(o): getattr(body, studio_name(o)) for o in STUDIO_OPTIONS}
        return s, Placement(mesh=self.mesh(body.mesh), method=body.method, blend=body.blend, **values, **drawings)

    def submit(self, body: InsertBody, kind: str):
        """Queue a preview or final render: the queue's room first (429), the session's
        source checked again (it is read anew), then the request (the command line's)."""
        if self.queue.waiting() >= self.queue.max_queued:
            raise StudioError(429, f"{self.queue.max_queued} renders wait already; wait for one or cancel one")
        s, p = self.placement(body)
        self.check_source(self.resolve(str(s.source)), str(s.source.relative_to(self.root))
                          if s.source.is_relative_to(self.root) else s.source.name)
        s.runs += 1
        sub = "previews" if kind == "preview" else "renders"
        stem = f"{s.source.stem}-{kind}-{s.runs:03d}"
        output = s.folder / sub / f"{stem}.png"
        output.parent.mkdir(exist_ok=True)
        req, argv = build_request(s, p, output, preview=(kind == "preview"))
        try:
            job = self.queue.submit(kind, p.method, req, argv=argv)
        except QueueFull as exc:
            raise StudioError(429, f"{exc}; wait for one or cancel one") from None
        job.session, job.argv, job.output = s.id, argv, output
        return job

    def job_json(self, job) -> dict:
        out = job.to_json()
        out["queue_position"] = self.queue.position(job) if job.state == "queued" else 0
        out["command_line"] = command_line(job.argv)
        if job.state == "done":
            files = {"composite": job.output, "mask": job.output.with_suffix(".mask.png"),
                     "json": job.output.with_suffix(".json")}
            for k, suffix in (("blend", ".blend"), ("envmap", ".envmap.exr"), ("matte", ".matte.png")):
                f = job.output.with_suffix(suffix)
                if f.is_file():
                    files[k] = f
            out["files"] = {k: f"/api/files/{f.relative_to(self.out)}" for k, f in files.items()}
            out["record"] = job.record
        return out


def create_app(studio: Studio) -> FastAPI:
    app = FastAPI(title="sunlit studio", docs_url=None, redoc_url=None, openapi_url=None)
    app.state.studio = studio
    app.add_middleware(Guard, studio=studio)       # Host, origin, token, body size, one-line failures

    @app.exception_handler(StudioError)
    async def _studio_error(request: Request, exc: StudioError):
        return JSONResponse({"error": str(exc)}, status_code=exc.status)

    @app.exception_handler(SunlitError)
    async def _sunlit_error(request: Request, exc: SunlitError):
        return JSONResponse({"error": str(exc)}, status_code=400)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError):
        first = exc.errors()[0] if exc.errors() else {}
        where = ".".join(str(x) for x in first.get("loc", ()) if x != "body")
        return JSONResponse({"error": f"malformed request: {where or 'body'}: {first.get('msg', 'invalid')}"},
                            status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException):
        return JSONResponse({"error": f"{exc.detail}: {request.method} {request.url.path}"},
                            status_code=exc.status_code)

    @app.get("/", response_class=HTMLResponse)
    def index():
        # the page holds this run's token: what it sends back with every request that changes something
        page = (STATIC / "index.html").read_text(encoding="utf-8").replace("{{token}}", studio.token)
        return HTMLResponse(page, headers={"Cache-Control": "no-store"})

    @app.get("/static/{name}")
    def static(name: str):
        p = STATIC / Path(name).name
        if not p.is_file():
            raise StudioError(404, f"no static file {name!r}")
        return FileResponse(p)

    @app.get("/api/list")
    def listing():
        return studio.listing()

    @app.post("/api/open")
    def open_(body: OpenBody):
        return studio.open(body.path).to_json()

    @app.get("/api/session/{sid}/{name}")
    def session_file(sid: str, name: str):
        s = studio.session(sid)
        p = s.folder / Path(name).name
        if not p.is_file() or not inside(p, s.folder):
            raise StudioError(404, f"no file {name!r} for this photo")
        return FileResponse(p)

    @app.post("/api/upload")
    def upload(file: UploadFile):
        return studio.store_upload(file.file, file.filename)

    @app.post("/api/drawing")
    def drawing(body: DrawingBody):
        s = studio.session(body.session)
        if body.kind not in DRAWING_KINDS:
            raise StudioError(400, f"unknown drawing {body.kind!r}; use one of {', '.join(DRAWING_KINDS)}")
        b64 = body.png.split(",", 1)[1] if body.png.startswith("data:") else body.png
        try:
            data = base64.b64decode(b64, validate=True)
        except (binascii.Error, ValueError):
            raise StudioError(400, "drawing: not base64 data") from None
        if len(data) > studio.max_upload:
            raise StudioError(413, "drawing too large")
        if sniff(data) != ".png":
            raise StudioError(415, "drawing: not a PNG by its content")
        # the page paints at the displayed photo's size (at most DISPLAY_SIZE): the same aspect, any scale;
        # checked from the PNG's header, before anything decodes it
        w, h = check_pixels(io.BytesIO(data), ".png", studio.max_pixels, "drawing")
        if abs(w * s.height / s.width - h) > 1.0 or w > s.width:
            raise StudioError(400, f"drawing: must be a PNG of the photo's size {s.width}x{s.height} "
                                   f"or of its aspect, smaller; got {w}x{h}")
        import cv2
        import numpy as np
        img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
        if img is None or img.shape[:2] != (h, w):
            raise StudioError(415, "drawing: the PNG does not decode")
        if img.ndim == 3 and img.shape[2] == 4:           # the canvas: strokes on transparent
            img = np.where(img[..., 3:4] > 0, img[..., :3], 0).astype(np.uint8)
        if (w, h) != (s.width, s.height):                 # to the photo's size (nearest: colours are labels)
            img = cv2.resize(img, (s.width, s.height), interpolation=cv2.INTER_NEAREST)
        name = f"{body.kind}.png"
        cv2.imwrite(str(s.folder / name), img)
        return {"name": name}

    @app.post("/api/sun")
    def sun(body: SunBody):
        return sun_from_user_lines(studio.session(body.session), body.lines, at=body.at, method=body.method,
                                   walls=body.wall_lines)

    @app.post("/api/preview")
    def preview(body: InsertBody):
        job = studio.submit(body, "preview")
        studio.queue.wait(job, timeout=600)
        out = studio.job_json(job)
        if job.state == "error":
            return JSONResponse(out, status_code=400)
        return out

    @app.post("/api/render")
    def render(body: InsertBody):
        return studio.job_json(studio.submit(body, "final"))

    @app.get("/api/jobs/{job_id}")
    def job(job_id: str):
        j = studio.queue.get(job_id)
        if j is None:
            raise StudioError(404, f"no job {job_id!r}")
        return studio.job_json(j)

    @app.post("/api/jobs/{job_id}/cancel")
    def cancel(job_id: str):
        j = studio.queue.cancel(job_id)
        if j is None:
            raise StudioError(404, f"no job {job_id!r}")
        studio.queue.wait(j, timeout=30)
        return studio.job_json(j)

    @app.get("/api/files/{path:path}")
    def files(path: str):
        p = resolve_under(studio.out, path)
        if not p.is_file():
            raise StudioError(404, f"{path}: not a file")
        return FileResponse(p, filename=p.name)

    return app


def is_loopback(host: str) -> bool:
    import ipaddress
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_host(host: str, root) -> None:
    """Warn when ``host`` is not a loopback address (the studio is then reachable from the network)."""
    import warnings

    from sunlit.errors import SunlitWarning
    if not is_loopback(host):
        warnings.warn(f"--host {host}: the studio is reachable from the network; whoever reaches it can read "
                      f"photos and meshes under {root} and run renders", SunlitWarning, stacklevel=3)


def check_port(host: str, port: int) -> None:
    """The address can be bound (before any work): else a one-line error naming the remedy."""
    import socket

    from sunlit.errors import ParameterError
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as exc:
            raise ParameterError(f"--host {host} --port {port}: cannot listen there ({exc.strerror or exc}); "
                                 "give another --port, or stop what uses it") from None


def serve(target=None, host: str = "127.0.0.1", port: int = 8765, root=None, out=None,
          max_upload: int = DEFAULT_MAX_UPLOAD, demo_size: int = 512):
    """``sunlit studio``: serve the studio for ``target`` (a photo or scene folder; none:
    the bundled demo) with ``root`` the folder paths must lie under (default: the
    target's folder, else the current one)."""
    import uvicorn

    from sunlit.errors import ParameterError
    if target is not None:
        target = Path(target)
        if not target.exists():
            raise InputFileError(f"{target}: no such photo or scene folder")
    root = Path(root) if root is not None else (target.resolve().parent if target is not None else Path.cwd())
    if not root.is_dir():
        raise ParameterError(f"--root {root}: not a folder")
    check_host(host, root)
    check_port(host, port)
    studio = Studio(root, out=out, max_upload=max_upload, host=host, port=port)
    if target is None:
        from sunlit.studio.demo import demo_folder
        target = demo_folder(studio.out, studio.queue, size=demo_size)
    studio.initial = str(target.resolve().relative_to(studio.root)) \
        if target.resolve().is_relative_to(studio.root) else None
    if studio.initial is None:
        raise ParameterError(f"{target}: not under --root {root}")
    app = create_app(studio)
    log.info("sunlit studio: open http://%s:%s/ (folder %s; Ctrl-C stops)", host if ":" not in host else f"[{host}]",
             port, studio.root)
    try:
        uvicorn.run(app, host=host, port=port, log_level="warning")
    finally:
        studio.queue.close()
    return 0


__all__ = ["MAX_UPLOADS", "Studio", "StudioError", "check_host", "check_port", "create_app", "is_loopback",
           "resolve_under", "serve", "sniff"]
