"""The ``sunlit`` command line: parse, call the library, report.

Every command is one function of the facade (``sunlit/__init__.py``) and its
flags are generated from the option schema (:mod:`sunlit.options`), in
argument groups that are the library's option groups; every value is checked
once, by the request the facade makes. User mistakes (bad files, bad flags,
missing optional dependencies, unwritable outputs) are printed as one line
``sunlit: error: ...`` with exit status 2 (a message that spans lines, such as
OpenCV's, is joined into one); nothing half-written is left behind.

Progress and notes come through :mod:`logging`: the CLI puts one handler on
the ``sunlit`` logger that prints ``sunlit: MESSAGE`` on stderr (info by
default; ``--quiet``: only warnings and errors, and no progress bars;
``--verbose``: debug lines too). A library warning
(:class:`~sunlit.errors.SunlitWarning`) is one line ``sunlit: warning: ...``;
other libraries' warnings and log lines are shown only with ``--verbose``, and
so is what native libraries (OpenEXR, libpng, RPly, Open3D, Blender) print on
the process's stdout and stderr (:func:`native_output_kept_apart`).
Ctrl-C exits with status 130 and SIGTERM with 143, removing temporary files;
``sunlit.__main__`` (the ``sunlit`` program) makes a Ctrl-C while Python is
still importing exit 130 too.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import logging
import os
import sys
import tempfile
import warnings

import sunlit
from sunlit import __version__
from sunlit import options as opt
from sunlit.errors import ParameterError, SunlitError, SunlitWarning
from sunlit.options import bench as bench_options
from sunlit.options.schema import ArgumentParser, HelpFormatter, add_arguments, values_from_args

log = logging.getLogger("sunlit.cli")


class Parser(ArgumentParser):
    """argparse with one-line errors (``sunlit: error: ...``, exit 2), reading negative
    comma-separated values (``--at -1,5``) as values."""

    def error(self, message):
        where = self.prog.removeprefix("sunlit").strip()      # "insert", "bench run"; none for sunlit itself
        said = f"{where}: {message}" if where else message
        self.exit(2, f"sunlit: error: {one_line(said)} (see {self.prog} --help)\n")


def one_line(text) -> str:
    """``text`` on one line: the lines of a message that spans several (OpenCV's) joined by spaces, and
    printable whatever bytes a path in it held (undecodable ones as ``\\xNN`` escapes)."""
    text = str(text).encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    return " ".join(part.strip() for part in text.splitlines() if part.strip())


#: Each command's one-line help and its --help description.
COMMANDS = {
    'insert': (
        'insert a 3D object into a photo with consistent sun and shadows',
        'Insert a mesh into a photograph. The object stands on the surface seen at --at (the proxy plane), is'
        ' lit by the environment map and the sunlight map (real shadows fall on it) and casts its shadow into'
        ' the photo through the shadow-catcher ratio (no double shadows). Maps come from --scene DIR '
        '(camera.json, depth.exr, normal.exr, shading.exr and optionally albedo.exr, shading_sun.exr, '
        'envmap.exr, lighting.json). Whatever is missing is estimated from the photo: the camera from '
        'vanishing points (`sunlit calibrate`; --fov/--K override), depth and normals from a box layout with '
        'the floor --camera-height below the camera, albedo and shading by the sun-matte decomposition '
        '(`sunlit decompose`), the sun direction from the shadows (`sunlit sun`), the envmap by reprojecting '
        'the photo. A bare photo works: sunlit insert photo.jpg --object bunny.ply --at X,Y --height 0.3 -o '
        'out.png'),
    'animate': (
        'move an object through an outdoor photo along a ground path (video or frames)',
        'Animate a mesh through a photograph (outdoor paper §4): the outdoor method estimates the sun, sky, '
        "surroundings and the ground's shadow matte once, then every frame places the object on the ground "
        'along the keyframed path and renders it with the same light - real shadows fall on it as it moves '
        'through them, its own shadow only darkens sunlit ground. Frames render in parallel processes. Path '
        'file: {"fps": 24, "keyframes": [{"frame": 0, "at": [COL, ROW]}, {"frame": 47, "at": [COL, ROW], '
        '"rotate": 90, "lift": 0.2}]} (pixels of the photo; positions interpolated on the ground plane; lift '
        'in scene units above the ground; at most 10000 frames).'),
    'sun': (
        'estimate the sun direction from the shadows in a photo',
        'Estimate the sun direction (projective-shading paper §3.1.2) from a bare photo, a scene folder, or '
        'both: what the folder lacks is estimated from the photo as `sunlit insert` does (the camera from '
        'vanishing points, a box or ground layout, the intrinsic layers). Sunlit and shadowed pixels from the '
        "shading, an initial direction from the first estimator of the method's list that gives one (the "
        "envmap's brightest direction, the screen-space visibility through the depth, the opening out of view,"
        ' the shading fits; outdoors the occluders in view first and the visible sky last), refined with the '
        'straight shadow edges of normal-aligned occluders; outdoors then checked against the sky. Prints the '
        'estimate as JSON (its confidence and rivals; a warning below 0.5 names the remedies); with -o draws '
        'the edges used (inliers red, the rest cyan) and the direction. Example: sunlit sun photo.jpg -o sun.png'),
    'calibrate': (
        'camera focal length, floor normal, horizon and room layout from a photo',
        'Calibrate a single photo from its straight lines: LSD segments, vanishing points (RANSAC), the focal'
        ' length from two orthogonal ones, the vertical one giving the floor normal and the horizon; then a '
        'box layout (floor, walls, ceiling) for depth and normals. Prints JSON (SPEC camera frame); -o draws '
        'the lines by direction, the horizon and the layout; --scene-out writes a scene folder (image, '
        'camera.json, depth.exr, normal.exr) for --scene.'),
    'decompose': (
        'albedo and shading (sun and environment parts) of a photo, no learned weights',
        'Intrinsic decomposition I = A * S of one photo. sun_matte: sunlit patches per surface are found (two'
        ' light levels), matted by closed-form matting, their sun/shadow ratio measured across the boundary; '
        'the shadow-free rest goes through colour Retinex. retinex: the plain baseline. Writes albedo.exr, '
        'shading.exr (and shading_sun.exr, shading_env.exr) and the image into DIR as a SPEC scene folder, '
        'plus decomposition.png (photo | albedo | shading | sun matte). The scale of A and S is not '
        "observable: the 90th percentile of the albedo's largest channel is set to 0.8."),
    'intrinsics': (
        'reflectance, sun, sky and indirect layers of a few photos of a sunlit scene',
        'Multi-view paper: structure from motion (COLMAP on the CPU) on the photos, PCA normals and a Poisson'
        ' proxy, sun / sky / indirect light at the points by ray casting against the proxy and the light '
        "probe (§5), then per chosen view the points' illumination propagated over the image (§7.1) and split"
        " into sun, sky and indirect by matting (§7.2); the points' sun visibility from the proxy's shadow "
        "rays, optionally refined by §6's mean-shift on candidate reflectance curves. The points are "
        'densified on the CPU (optical flow between neighbouring views, triangulated). Without a probe '
        "(--sky perez) a Perez sky is fitted to the views' sky pixels; without a sun (--sun auto) the sun is "
        "the one whose proxy shadows best split the points into bright and dark. The sun's irradiance is "
        "--sun-irradiance (what a gray card in the sun gives) or measured on the reconstructed ground in sun "
        'and in shadow; the photos are taken as one exposure. Writes per view reflectance.exr, sun.exr, '
        'sky.exr, indirect.exr, layers.png and a SPEC scene folder (camera.json with world_to_camera; '
        'sunlit insert --scene runs on it), plus points.ply and proxy.ply (binary PLY), sparse/0/ (the COLMAP '
        "model in the layers' world: open it in COLMAP's GUI, or pass it back with --colmap) and record.json."),
    'edit': (
        'recolour a material or warm the sun in a view of `sunlit intrinsics` layers',
        'Multi-view paper §8: one view of a layers folder rebuilt as R (S_sun + S_sky + S_ind) with the '
        "material under a mask given a new mean colour (its texture and its shadows kept) and / or the sun's "
        "colour moved towards a low sun's (its brightness kept; the sky left alone). With no change the "
        'result is the photo itself.'),
    'lights': (
        'light sources (sun, lamps) of a scanned room or an HDR panorama, as a lights file',
        "Light-source paper §4.1-4.2. A scan folder (mesh, frames.json with each frame's K and cam_from_world"
        ' or an undistorted COLMAP model, optional 16-bit depth PNGs; docs/SPEC.md): the frames are '
        'linearised, every mesh vertex is reprojected into every frame (depth test), the per-frame exposures '
        'and vertex radiance solved (Eqs. 1-2), a panorama of the relit mesh rendered from the capture pose '
        "nearest the mesh's centre, point lights detected on its illuminance map (Eq. 3: blur, peak, flood "
        'fill, ellipse cone, spherical Gaussian fit) and placed with its distance map, and the sun found '
        "among the frames' depth-less (window) pixels. One HDR panorama (.hdr/.exr, 2:1): the same detection;"
        ' the brightest light is reported as the sun, the rest as distant lights. Writes the lights file '
        "(JSON, docs/SPEC.md 'A lights file'), which sunlit insert --lights reads."),
    'demo': (
        'render an example sunlit scene and insert the bundled bunny into it',
        'Renders a small sunlit courtyard with Cycles (photo plus exact depth, normals, albedo, shading, '
        "envmap and sun: a SPEC scene folder), inserts the bundled Stanford bunny where the pergola's shadows"
        ' cross, and writes the composite beside a fully path-traced ground truth.'),
    'bench': (
        'make benchmark cases with ground truth, and score methods on them',
        'Ground-truth benchmark (LightSOC-style synthetic sunlit rooms).'),
    'bench make': (
        'render benchmark cases (scene folders + path-traced insertions)',
        'Render N procedural sunlit rooms as SPEC scene folders, each with the fully path-traced insertion of'
        ' an object near a real shadow edge (kept apart in gt/ for scoring). Existing cases are kept, so an '
        'interrupted run resumes. About 1-2 minutes per case at 512 px on 2 cores.'),
    'bench run': (
        'score a method on benchmark cases (SSIM/MSE, shadows, sun error, timings)',
        'Run an insertion method on every case of DIR in a mode (what the method is given: given = every map,'
        ' intrinsics = photo, camera, depth, normal, albedo, shading; geometry = photo, camera, depth, '
        'normal; image = the photo) and score it against the path-traced insertions. Writes '
        'DIR/results/METHOD-MODE/ (results.md/.csv/.json, contact_sheet.png) and DIR/results/summary.md.'),
    'dataset': (
        'synthetic training data in scanned rooms (BOP + COCO)',
        'Objects dropped with physics onto scanned rooms, lit with the lights found in each scan and exposed '
        'like each frame, composited into the real frames, annotated in BOP format (6D poses, masks, boxes) '
        'and COCO.'),
    'dataset make': (
        'make (or resume) a dataset',
        'For every scan under --scans (sub-folders in the `sunlit lights` scan format, e.g. the cases of '
        '`sunlit bench make --kind scan`): its lights.json (else `sunlit lights` runs on it), '
        '--frames-per-scan frames, each with objects dropped by rigid-body physics onto free floor and table '
        "areas in view, rendered with the scan as a shadow catcher, the frame's exposure applied, composited "
        'into the frame. A rerun of the same command skips the frames that exist (resume after a crash); a '
        'folder holding a different dataset is refused.'),
    'dataset check': (
        'validate a BOP dataset',
        'Check every file: sizes, ids, counts and boxes against the masks, the model projected with its pose '
        'against its mask (IoU >= 0.9), depth against the posed model, the COCO file. Exit status 1 when a '
        'problem is found.'),
    'dataset show': (
        'contact sheet of a dataset (masks, boxes, axes)',
        "The first images with each visible mask tinted, its box and the model's axes (x red, y green, z "
        'blue) projected with its annotated pose.'),
    'studio': (
        'the insertion workflow in the browser (place, draw sun lines, preview, render)',
        'Serve a local web app: open a photo, scene folder or fSpy project, see what sunlit estimates'
        " (calibration lines by vanishing direction, horizon, layout, openings, the sun's direction and the"
        " shadow edges it used, "
        'the sunlit mask, the shadow matte), click where the object stands, drag sun lines (occluder point ->'
        ' its shadow), paint scribbles and material strokes, get a preview in seconds and the final render '
        'with its composite, mask, JSON, envmap and .blend. Every run is a `sunlit insert` run; the page '
        'shows its command line. Without PHOTO it opens the bundled example (rendered once). Paths are only '
        'served from under --root.'),
}


# ---------------------------------------------------------------------------
# Logging: one handler on the `sunlit` logger, the library's warnings through it
# ---------------------------------------------------------------------------

PREFIX = {logging.DEBUG: "debug: ", logging.INFO: "", logging.WARNING: "warning: ", logging.ERROR: "error: "}


class _Stderr(logging.Handler):
    """``sunlit: [LEVEL: ]MESSAGE`` on the current stderr (``others``: a record of another library,
    its logger named)."""

    def __init__(self, others: bool = False):
        super().__init__()
        self.others = others

    def emit(self, record):
        try:
            prefix = PREFIX.get(record.levelno, "error: " if record.levelno > logging.ERROR else "")
            name = f"{record.name}: " if self.others else ""
            print(f"sunlit: {'debug: ' if self.others else prefix}{name}{one_line(record.getMessage())}",
                  file=sys.stderr, flush=True)
        except Exception:  # pragma: no cover - as logging.Handler does
            self.handleError(record)


def _show_warning(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, SunlitWarning):
        logging.getLogger("sunlit").warning("%s", message)
    else:                       # another library's: only with --verbose
        logging.getLogger("sunlit").debug("%s: %s (%s:%s)", category.__name__, message, filename, lineno)


@contextlib.contextmanager
def logging_to_stderr(level: int = logging.INFO):
    """While the command runs: the ``sunlit`` logger's records at ``level`` and up, and the
    library's warnings, as one line each on stderr; other libraries' log records only at
    debug level (``--verbose``), nothing of theirs otherwise."""
    logger, root = logging.getLogger("sunlit"), logging.getLogger()
    handler = _Stderr()
    others = _Stderr(others=True) if level <= logging.DEBUG else logging.NullHandler()
    saved = logger.level, logger.propagate, warnings.showwarning
    logger.addHandler(handler)
    logger.setLevel(level)
    logger.propagate = False
    root.addHandler(others)
    warnings.showwarning = _show_warning
    try:
        yield logger
    finally:
        logger.removeHandler(handler)
        root.removeHandler(others)
        logger.level, logger.propagate, warnings.showwarning = saved


def _stream_on(fd: int):
    """Whether ``sys.stdout`` / ``sys.stderr`` write to file descriptor ``fd`` (not a capture)."""
    stream = {1: sys.stdout, 2: sys.stderr}[fd]
    try:
        return stream.fileno() == fd
    except (AttributeError, OSError, ValueError):
        return False


def _flush_c_streams() -> None:
    """``fflush(NULL)``: what the C library's stdio still buffers, written out now."""
    import ctypes
    with contextlib.suppress(Exception):
        ctypes.CDLL(None).fflush(None)


#: Where the command line's own output goes (the JSON records): the real stdout while a command runs.
_STDOUT: list = []


def _out():
    return _STDOUT[-1] if _STDOUT else sys.stdout


@contextlib.contextmanager
def native_output_kept_apart():
    """While the command runs, what other libraries print - on file descriptors 1
    and 2 from native code (OpenEXR's and libpng's warnings, RPly's errors,
    Blender), or on ``sys.stdout`` from Python (Open3D's warnings: they would
    break the JSON a command prints) - goes to a temporary file. sunlit's own
    lines keep the real streams: ``sys.stderr`` (its records, progress bars) and
    :func:`_out` (the JSON). Lines of sunlit's own that reached the descriptors
    (a worker process's) are shown after."""
    sys.stdout.flush()
    sys.stderr.flush()
    streams, opened = (sys.stdout, sys.stderr), []

    def stream_on(fd, like):        # a Python text stream writing to descriptor ``fd``, encoded as ``like``
        opened.append(io.TextIOWrapper(os.fdopen(fd, "wb", buffering=0), line_buffering=True,
                                       encoding=getattr(like, "encoding", None) or "utf-8",
                                       errors="backslashreplace"))
        return opened[-1]
    with tempfile.TemporaryFile() as sink:
        saved, out = {fd: os.dup(fd) for fd in (1, 2)}, None
        try:
            out, err = (stream_on(os.dup(saved[fd]), streams[fd - 1]) if _stream_on(fd) else streams[fd - 1]
                        for fd in (1, 2))
            _STDOUT.append(out)
            for fd in (1, 2):
                os.dup2(sink.fileno(), fd)
            sys.stdout, sys.stderr = stream_on(os.dup(sink.fileno()), streams[0]), err
            yield
        finally:
            for stream in (sys.stdout, sys.stderr, *opened):
                with contextlib.suppress(Exception):
                    stream.flush()
            _flush_c_streams()             # what C's stdio still buffers goes to the sink, not after it
            for fd in (1, 2):
                os.dup2(saved[fd], fd)
                os.close(saved[fd])
            if out in _STDOUT:
                _STDOUT.remove(out)
            sys.stdout, sys.stderr = streams
            for stream in opened:
                with contextlib.suppress(Exception):
                    stream.close()
        sink.seek(0)
        own = [ln for ln in sink.read().decode("utf-8", "replace").splitlines() if ln.startswith("sunlit: ")]
    for line in own:
        print(line, file=sys.stderr)


def _add_verbosity(p, top: bool = False):
    g = p.add_argument_group("output") if top else p
    x = g.add_mutually_exclusive_group()
    default = False if top else argparse.SUPPRESS      # a command's flag overrides the global one
    x.add_argument("-q", "--quiet", action="store_true", default=default,
                   help="only warnings and errors on stderr: no progress lines or bars")
    x.add_argument("-v", "--verbose", action="store_true", default=default,
                   help="also debug lines, and other libraries' warnings")


def _level(args) -> int:
    quiet, verbose = getattr(args, "quiet", False), getattr(args, "verbose", False)
    if quiet and verbose:
        raise ParameterError("give --quiet or --verbose, not both")
    return logging.WARNING if quiet else logging.DEBUG if verbose else logging.INFO


def _progress(args, values: dict | None = None) -> bool:
    """Progress bars: not with --quiet, nor with the command's --no-progress."""
    return not getattr(args, "quiet", False) and (values or {}).get("progress", True)


# ---------------------------------------------------------------------------
# The commands: the parser of each (generated from its options) and what it does
# ---------------------------------------------------------------------------


def _command(sub, name: str, options, run, sections=None, required_exclusive=()):
    """A command's parser: its flags from ``options``, ``run(args, values)`` what it does."""
    help_, description = COMMANDS[name]
    p = sub.add_parser(name.split()[-1], help=help_, description=description, formatter_class=HelpFormatter)
    add_arguments(p, options, sections, required_exclusive)
    _add_verbosity(p)
    p.set_defaults(func=lambda args: run(args, values_from_args(args, options)))
    return p


def _command_group(sub, name: str):
    """A command with subcommands (``bench``, ``dataset``): its subparsers; without a
    subcommand it prints its help and exits 2."""
    help_, description = COMMANDS[name]
    p = sub.add_parser(name, help=help_, description=description, formatter_class=HelpFormatter)
    _add_verbosity(p)
    p.set_defaults(func=lambda args: (p.print_help(file=_out()), 2)[1])
    return p.add_subparsers(dest=f"{name}_command", metavar="SUBCOMMAND", parser_class=Parser)


def _json(record) -> int:
    print(json.dumps(record, indent=2), file=_out(), flush=True)
    return 0


def insert_request(args) -> opt.InsertRequest:
    """The request ``sunlit insert`` makes of its parsed flags (the facade's, with the progress bar on)."""
    values = values_from_args(args, opt.INSERT)
    return opt.insert_request(values.pop("method"), progress=_progress(args), **values)


def run_insert(args, values):
    record = sunlit.insert(progress=_progress(args), **values)
    t = record["timings"]
    log.info("wrote %s (+ .mask.png, .json) in %.1f s (render %.1f s)", values["output"], sum(t.values()),
             t.get("render", 0))
    return 0


def run_animate(args, values):
    rec = sunlit.animate(progress=_progress(args), **values)
    t = rec["timings"]
    log.info("wrote %s (%d frames at %g fps) in %.1f s (estimate %.1f s, frames %.1f s on %d processes)",
             values["output"], rec["frames"], rec["fps"], t["total"], t["estimate"], t["render"], rec["jobs"])
    return 0


def run_lights(args, values):
    values["progress"] = _progress(args, values)
    rec = sunlit.lights(**values)
    kinds = [r["type"] for r in rec["lights"]]
    counts = ", ".join(f"{kinds.count(k)} {k}" for k in dict.fromkeys(kinds))
    log.info("wrote %s: %d lights (%s) in %.1f s", values["output"], len(kinds), counts, rec["timings"]["total"])
    return 0


def run_edit(args, values):
    done = sunlit.edit(**values)
    log.info("wrote %s: %s on %s", values["output"], ", ".join(k for k in done if k != "view"), values["view"])
    return 0


def run_intrinsics(args, values):
    values["progress"] = _progress(args, values)
    rec = sunlit.intrinsics(**values)
    log.info("wrote %s: %d views from %d registered photos, %d points", values["output"], len(rec["views"]),
             len(rec["registered"]), rec["points"])
    return 0


def run_bench_run(args, values):
    return _json(sunlit.run_benchmark(values.pop("dir"), progress=_progress(args), **values))


def run_dataset_make(args, values):
    lo, hi = opt.parse_range(values.pop("objects_per_frame"))
    progress = _progress(args, {"progress": values.pop("progress")})
    scans, objects, output = values.pop("scans"), values.pop("objects"), values.pop("output")
    return _json(sunlit.make_dataset(scans, objects, output, progress=progress, objects_min=lo, objects_max=hi,
                                     **values))


def run_dataset_check(args, values):
    report = sunlit.check_dataset(values["dir"], limit=values["limit"], progress=_progress(args, values))
    for line in report["problems"][:50]:
        print(f"sunlit: problem: {one_line(line)}", file=sys.stderr)
    report["problems_count"] = len(report.pop("problems"))
    _json(report)
    return 1 if report["problems_count"] else 0


def run_dataset_show(args, values):
    log.info("wrote %s", sunlit.show_dataset(values.pop("dir"), values.pop("output"), **values))
    return 0


def build_parser():
    parser = Parser(
        prog="sunlit",
        description="Estimate how a photographed scene is lit (sun, sky, environment, shadows) "
                    "and insert virtual 3D objects with consistent shadows. Progress goes to stderr "
                    "(sunlit: ...); --quiet / --verbose, before or after the command, change how much.")
    parser.add_argument("--version", action="version", version=f"sunlit {__version__}")
    _add_verbosity(parser, top=True)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    _command(sub, "insert", opt.INSERT, run_insert, opt.insert.SECTIONS)
    _command(sub, "animate", opt.ANIMATE, run_animate, opt.insert.SECTIONS)
    _command(sub, "sun", opt.SUN, lambda args, v: _json(sunlit.estimate_sun(**v)), opt.commands.PHOTO_SECTION)
    _command(sub, "calibrate", opt.CALIBRATE, lambda args, v: _json(sunlit.calibrate(**v)),
             opt.commands.PHOTO_SECTION)
    _command(sub, "decompose", opt.DECOMPOSE, lambda args, v: _json(sunlit.decompose(**v)),
             opt.commands.PHOTO_SECTION)
    _command(sub, "intrinsics", opt.INTRINSICS, run_intrinsics, required_exclusive=("environment", "sun"))
    _command(sub, "edit", opt.EDIT, run_edit)
    _command(sub, "lights", opt.LIGHTS, run_lights)
    _command(sub, "demo", opt.DEMO, lambda args, v: _json(sunlit.demo(progress=_progress(args), **v)))
    bench = _command_group(sub, "bench")
    _command(bench, "bench make", opt.BENCH_MAKE,
             lambda args, v: _json(sunlit.make_benchmark(v.pop("out"), progress=_progress(args), **v)))
    _command(bench, "bench run", opt.BENCH_RUN, run_bench_run, bench_options.SECTIONS)
    dataset = _command_group(sub, "dataset")
    _command(dataset, "dataset make", opt.DATASET_MAKE, run_dataset_make)
    _command(dataset, "dataset check", opt.DATASET_CHECK, run_dataset_check)
    _command(dataset, "dataset show", opt.DATASET_SHOW, run_dataset_show)
    _command(sub, "studio", opt.STUDIO, lambda args, v: sunlit.serve_studio(**v))
    return parser


def main(argv=None, standalone: bool | None = None):
    """Run the command line; returns the exit status. ``standalone`` (default:
    when ``argv`` is None, i.e. the ``sunlit`` program) installs the
    process-wide signal guard (:func:`sunlit.io.atomic.install_exit_on_signal`)."""
    from sunlit.io.atomic import install_exit_on_signal, remove_temporaries, stopping, wait_for_exit
    standalone = argv is None if standalone is None else standalone
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:          # a flag error was printed in one line: exit 2; --help, --version: 0
        if exc.code == 2:
            return 2
        raise
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    if standalone:
        install_exit_on_signal()      # Ctrl-C (130) and SIGTERM (143) remove the temporaries, anywhere
    try:
        level = _level(args)
    except ParameterError as exc:
        print(f"sunlit: error: {one_line(exc)}", file=sys.stderr)
        return 2
    native = contextlib.nullcontext() if level <= logging.DEBUG else native_output_kept_apart()
    from sunlit.io.run_record import command_line
    called = command_line(["sunlit", *(sys.argv[1:] if argv is None else argv)])   # each record's "run"
    with logging_to_stderr(level) as logger, native, called:
        try:
            return args.func(args)
        except BaseException as exc:
            if stopping():               # the signal guard is ending the process: its exit status, not this error
                wait_for_exit()
            if isinstance(exc, SunlitError):
                logger.error("%s", exc)
                return 2
            if isinstance(exc, KeyboardInterrupt):
                print("sunlit: interrupted; nothing written", file=sys.stderr)
                return 130
            raise
        finally:
            remove_temporaries()


if __name__ == "__main__":
    sys.exit(main())
