"""sunlit: estimate how a photographed scene is lit and insert virtual objects
into it with consistent shadows.

The facade: every command of the command line, from Python in one call with
the same options (by keyword: the command line's flag ``--sun-dir`` is
``sun_dir=``), the same checks and the same messages::

    import sunlit
    record = sunlit.insert("photo.jpg", object="chair.glb", at=(412, 388), height=0.9,
                           output="out.png", scene="my_scene/", samples=32)
    video = sunlit.animate(object="bunny.ply", height=0.3, path="path.json", output="walk.mp4", scene="yard/")
    sun = sunlit.estimate_sun("photo.jpg")                   # the `sunlit sun` record (a bare photo works)
    camera = sunlit.calibrate("photo.jpg", scene_out="my_scene/")
    layers = sunlit.decompose("photo.jpg", output="layers/")
    views = sunlit.intrinsics("photos/", "layers/", envmap="probe.exr", sun_dir=(0.3, -0.8, 0.5))
    sunlit.edit("layers/", "a.jpg", "warm.png", sunset=0.6)
    lamps = sunlit.lights("scan/", "lights.json")            # the `sunlit lights` file
    summary = sunlit.make_dataset("scans/", "models/", "dataset/", frames_per_scan=50, jobs=2)  # BOP
    report = sunlit.check_dataset("dataset/")
    cases = sunlit.make_benchmark("bench/", cases=4)
    scores = sunlit.run_benchmark("bench/", method="projective", mode="image")
    folder = sunlit.load_scene("my_scene/")                  # a SceneFolder (linear arrays)
    result = sunlit.render(description)                      # a sunlit.scene.Scene -> RenderResult

Each function's options are defined once in :mod:`sunlit.options` (the
command line is generated from the same definitions). Progress and notes
go to the ``sunlit`` logger (:mod:`logging`; nothing is printed); results the
user should know about are :class:`~sunlit.errors.SunlitWarning` warnings;
mistakes the user can fix raise :class:`~sunlit.errors.SunlitError`.

Packages (docs/layout.md): ``io`` (images, EXR, scene folders, outputs),
``geometry`` (camera, planes, homographies, placement, layouts), ``lighting``
(envmaps, spherical harmonics, sunlight maps, sun and sky estimation, the
outdoor solve), ``scene`` (the renderer-agnostic description), ``render``
(Blender Cycles; the package ``sunlit.render.cycles`` and its physics are the only
modules importing ``bpy``), ``compositing``, ``estimation`` (photo-only completion), ``options``
(every command's options and requests), ``pipelines`` (one module per paper's
method) and ``bench``. Importing ``sunlit`` loads only the option
definitions (no numpy, OpenCV or Blender).
"""
import logging

from sunlit import options as _options
from sunlit.options.insert import METHODS
from sunlit.options.schema import describe as _describe

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())


def _with_options(table, skip=(), methods=()):
    """Fills the docstring's ``{options}`` with the options of ``table`` (generated: it cannot drift)."""
    def decorate(fn):
        fn.__doc__ = fn.__doc__.replace("{options}", _indent(_describe(table, skip, methods)))
        return fn
    return decorate


def _recorded(fn):
    """The call is recorded for the run's record (:func:`sunlit.io.run_record.facade_call`):
    a record written by a library call says it was one, and how it was called."""
    import functools

    @functools.wraps(fn)
    def call(*args, **kwargs):
        from sunlit.io.run_record import facade_call
        with facade_call(fn.__name__, args, kwargs):
            return fn(*args, **kwargs)
    return call


def _run(req, inputs=()) -> dict:
    """The record of this run (:func:`sunlit.io.run_record.run_record`): how it was called, the
    version, the inputs' SHA-256 and the options after defaults."""
    from sunlit.io.run_record import run_record
    return run_record(req, inputs=inputs)


def _with_run(req, record: dict) -> dict:
    record["run"] = _run(req)
    return record


def _indent(text: str) -> str:
    return "\n".join(("    " + line) if line else line for line in text.splitlines()).lstrip()


# ---------------------------------------------------------------------------
# Insertion
# ---------------------------------------------------------------------------


@_with_options(_options.INSERT_KEYWORDS, skip=("image", "object", "at", "height", "output", "scene", "at_name"),
               methods=METHODS)
@_recorded
def insert(image=None, *, object, at, height, output, scene=None, method: str = "projective", **options) -> dict:
    """Insert ``object`` (a mesh file) into a photo (`sunlit insert`); writes ``output``,
    ``OUT.mask.png`` and ``OUT.json`` and returns the record.

    Parameters
    ----------
    image : path, optional
        The photo (default: the scene folder's ``image.png``).
    object : path
        OBJ, PLY, STL, glTF or GLB.
    at : (col, row)
        Where the object stands, in the photo's pixels (fractional allowed:
        integers are pixel centres, SPEC).
    height : float
        The object's height in scene units.
    output : path
        ``OUT.png``, ``.jpg`` or ``.exr``.
    scene : path, optional
        A SPEC scene folder; whatever it lacks is estimated from the photo.
    method : "projective" (default), "outdoor", "envmap" or "texture"
        An option the method ignores is refused (``sun_scribbles`` with "projective").

    Other Parameters
    ----------------
    {options}

    Returns
    -------
    dict, the JSON record (SPEC "Object insertion").

    Raises
    ------
    sunlit.errors.SunlitError
        For any input the user can fix (the message says how).

    Examples
    --------
    >>> sunlit.insert(object="bunny.ply", at=(160, 200), height=0.3, output="out.png",
    ...               scene="sunlit-demo/scene", samples=16)           # doctest: +SKIP
    """
    req = _options.insert_request(method, image=image, object=object, at=at, height=height, output=output,
                                  scene=scene, **options)
    return run_insertion(req, method)


@_recorded
def run_insertion(req, method: str = "projective") -> dict:
    """Run a checked :class:`~sunlit.options.InsertRequest` with ``method`` (what
    :func:`insert` does once the request is made; the studio's worker runs its
    requests so).

    Parameters
    ----------
    req : sunlit.options.InsertRequest
        The insertion (:func:`sunlit.options.insert_request` makes one of keyword arguments).
    method : "projective" (default), "outdoor", "envmap" or "texture"

    Returns
    -------
    dict, the JSON record (SPEC "Object insertion").

    Examples
    --------
    >>> req = sunlit.options.insert_request(object="bunny.ply", at=(160, 200), height=0.3,
    ...                                     output="out.png", scene="sunlit-demo/scene")
    >>> sunlit.run_insertion(req)["samples"]                          # doctest: +SKIP
    64
    """
    from sunlit.errors import ParameterError
    if method == "projective":
        from sunlit.pipelines.projective import insert as run
    elif method == "outdoor":
        from sunlit.pipelines.outdoor import insert as run
    elif method == "envmap":
        from sunlit.pipelines.baselines import insert_envmap as run
    elif method == "texture":
        from sunlit.pipelines.baselines import insert_texture as run
    else:
        raise ParameterError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    return run(req)


@_with_options(_options.ANIMATE_KEYWORDS, skip=("image", "object", "height", "path", "output", "scene"))
@_recorded
def animate(image=None, *, object, height, path, output, scene=None, progress: bool = False, **options) -> dict:
    """Move ``object`` through an outdoor photo along a keyframed ground path
    (`sunlit animate`, the outdoor method); writes ``OUT.mp4`` (+ ``OUT.json``) or a
    folder of PNG frames and returns the record.

    Parameters
    ----------
    image : path, optional
        The photo (default: the scene folder's).
    object : path
        The mesh.
    height : float
        The object's height in scene units.
    path : path or dict
        The keyframes file (``{"fps": 24, "keyframes": [{"frame": 0, "at": [COL, ROW]}, ...]}``)
        or its content.
    output : path
        ``OUT.mp4`` or a new / empty folder.
    scene : path, optional
        A SPEC scene folder.
    progress : bool
        A frames bar on stderr.

    Other Parameters
    ----------------
    {options}

    Returns
    -------
    dict, the animation's record (frames, fps, sun direction, timings).

    Examples
    --------
    >>> sunlit.animate(object="bunny.ply", height=0.3, path="path.json", output="frames/",
    ...                scene="yard/", samples=16)["frames"]                # doctest: +SKIP
    48
    """
    from sunlit.pipelines import outdoor
    from sunlit.pipelines.animate import animate as run
    req = _options.animate_request(image=image, object=object, height=height, path=path, output=output,
                                   scene=scene, **options)
    return run(req, outdoor, progress=progress)


# ---------------------------------------------------------------------------
# Estimation on its own
# ---------------------------------------------------------------------------


@_with_options(_options.SUN, skip=("image", "scene"))
@_recorded
def estimate_sun(image=None, *, scene=None, **options) -> dict:
    """The sun direction from the shadows of a photo (`sunlit sun`, §3.1.2): a bare photo, a scene
    folder, or both; what the folder lacks (camera, depth, normals, the intrinsic layers) is estimated
    from the photo as :func:`insert` does.

    Parameters
    ----------
    image : path, optional
        The photo (default: the scene folder's).
    scene : path, optional
        A scene folder (SPEC); its camera.json, depth.exr, normal.exr, shading.exr and envmap.exr are
        used when present.

    Other Parameters
    ----------------
    {options}

    Returns
    -------
    dict, the record: ``sun_direction`` (towards the sun, camera space), the estimator
    used, its confidence and rivals, the shadow edges; ``photo_only`` (what was estimated
    from the photo) for a bare photo; ``overlay`` when drawn.

    Examples
    --------
    >>> sunlit.estimate_sun(scene="my_scene/", overlay="edges.png")["sun_direction"]   # doctest: +SKIP
    [0.31, -0.84, 0.44]
    >>> sunlit.estimate_sun("street.jpg", method="outdoor")["sun_confidence"]          # doctest: +SKIP
    0.82
    """
    from sunlit.pipelines.sun import estimate_sun as run
    req = _options.SunRequest.of(scene=scene, image=image, **options)
    return _with_run(req, run(req.image, req.scene_dir, at=req.at, refine=req.refine, overlay=req.overlay,
                              max_size=req.max_size, sun_side=req.sun_side, method=req.method, sky_sun=req.sky_sun,
                              photo=req.photo))


@_with_options(_options.CALIBRATE, skip=("image",))
@_recorded
def calibrate(image, **options) -> dict:
    """Camera, floor, horizon and room layout of one photo from its straight lines
    (`sunlit calibrate`).

    Parameters
    ----------
    image : path
        The photo.

    Other Parameters
    ----------------
    {options}

    Returns
    -------
    dict, the record (SPEC camera frame): camera, vanishing points, floor plane,
    camera height, layout; ``overlay`` / ``scene_folder`` when written.

    Examples
    --------
    >>> sunlit.calibrate("room.jpg", scene_out="room_scene/")["camera"]["width"]   # doctest: +SKIP
    1024
    """
    from sunlit.pipelines.photo import calibrate as run
    req = _options.CalibrateRequest.of(image=image, **options)
    return _with_run(req, run(req.image, req.photo, overlay=req.overlay, scene_out=req.scene_out,
                              max_size=req.max_size,
                              fspy_out=req.fspy_out))


@_with_options(_options.DECOMPOSE, skip=("image", "output", "scene"))
@_recorded
def decompose(image=None, *, output, scene=None, **options) -> dict:
    """Albedo and shading (and its sun and environment parts) of one photo, written
    as a SPEC scene folder with ``decomposition.png`` (`sunlit decompose`).

    Parameters
    ----------
    image : path, optional
        The photo (default: the scene folder's).
    output : path
        The folder to write.
    scene : path, optional
        A scene folder whose normals give the surfaces.

    Other Parameters
    ----------------
    {options}

    Returns
    -------
    dict, the record (the decomposition's notes, the files written).

    Examples
    --------
    >>> sunlit.decompose("room.jpg", output="layers/", method="retinex")["files"]   # doctest: +SKIP
    ['albedo.exr', 'decomposition.png', 'image.png', 'shading.exr']
    """
    from sunlit.pipelines.photo import decompose as run
    req = _options.DecomposeRequest.of(image=image, output=output, scene=scene, **options)
    return _with_run(req, run(req.image, req.output, scene_dir=req.scene_dir, method=req.method, photo=req.photo,
                              max_size=req.max_size))


@_with_options(_options.INTRINSICS, skip=("photos", "output", "progress"))
@_recorded
def intrinsics(photos, output, *, progress: bool = False, **options) -> dict:
    """Reflectance, sun, sky and indirect layers of a few photos of a sunlit scene
    (`sunlit intrinsics`, the multi-view paper); writes the layers folder and returns its record.

    Parameters
    ----------
    photos : path
        A folder of 10-30 photos of the scene at one time of day.
    output : path
        The layers folder to write.
    progress : bool
        A steps bar on stderr.

    Other Parameters
    ----------------
    {options}

    Returns
    -------
    dict, the record (registered views, points, the sun, each view's layers).

    Examples
    --------
    >>> sunlit.intrinsics("photos/", "layers/", envmap="probe.exr", sun_dir=(0.3, -0.8, 0.5))["views"]
    ... # doctest: +SKIP
    """
    from sunlit.pipelines.rich_intrinsics import decompose_views
    return decompose_views(_options.IntrinsicsRequest.of(photos=photos, output=output, progress=progress, **options))


@_with_options(_options.EDIT, skip=("layers", "view", "output"))
def edit(layers, view, output, **options) -> dict:
    """One view of a `sunlit intrinsics` layers folder rebuilt with a material
    recoloured and / or the sun warmed (`sunlit edit`, the multi-view paper §8).

    Parameters
    ----------
    layers : path
        The layers folder.
    view : str
        The decomposed photo to edit (its file name).
    output : path
        The edited view (PNG / JPEG: sRGB; EXR: linear).

    Other Parameters
    ----------------
    {options}

    Returns
    -------
    dict, what was done (``view``, ``recolour``, ``sunset``).

    Examples
    --------
    >>> sunlit.edit("layers/", "a.jpg", "warm.png", sunset=0.6)          # doctest: +SKIP
    {'view': 'a.jpg', 'sunset': 0.6}
    """
    from sunlit.pipelines.rich_intrinsics import edit_view
    req = _options.EditRequest.of(layers=layers, view=view, output=output, **options)
    return edit_view(req.layers, req.view, req.output, mask=req.recolour, albedo=req.albedo, sunset=req.sunset)


@_with_options(_options.LIGHTS, skip=("source", "output", "progress"))
@_recorded
def lights(source, output, *, progress: bool = False, **options) -> dict:
    """Light sources of a scan folder or an HDR panorama (`sunlit lights`); writes the
    lights file ``output`` (and the optional overlay / panorama) and returns it as a dict.

    Parameters
    ----------
    source : path
        A scan folder (docs/SPEC.md) or an equirectangular HDR panorama.
    output : path
        The lights file (``.json``).
    progress : bool
        Progress bars on stderr.

    Other Parameters
    ----------------
    {options}

    Returns
    -------
    dict, the lights file (SPEC "A lights file").

    Examples
    --------
    >>> sunlit.lights("room.hdr", "lights.json")["lights"][0]["direction"]   # doctest: +SKIP
    """
    from sunlit.pipelines.lights import find_lights
    req = _options.LightsRequest.of(source=source, output=output, progress=progress, **options)
    return find_lights(req.source, req.output, overlay=req.overlay, panorama_out=req.panorama_out,
                       response=req.response, max_lights=req.max_lights, panorama_width=req.panorama_width,
                       progress=req.progress, run=_run(req, inputs=[("--response", req.response)]))


# ---------------------------------------------------------------------------
# Datasets and benchmarks
# ---------------------------------------------------------------------------


@_with_options(_options.DatasetOptions.OPTIONS)
@_recorded
def make_dataset(scans, objects, output, *, jobs: int = 1, ray: str | None = None, progress: bool = False,
                 **options) -> dict:
    """A BOP dataset of objects dropped into the scans of ``scans`` (`sunlit dataset make`);
    resumes a partly made ``output``.

    Parameters
    ----------
    scans : path
        A folder of scan folders.
    objects : path
        A folder of object meshes.
    output : path
        The dataset folder.
    jobs : int
        Images rendered in parallel processes.
    ray : str, optional
        Run the images as Ray tasks: "local", "auto" or HOST:PORT.
    progress : bool
        A frames bar on stderr.

    Other Parameters
    ----------------
    {options}

    Returns
    -------
    dict, the summary the command prints (frames made and skipped, timings).

    Examples
    --------
    >>> sunlit.make_dataset("scans/", "models/", "dataset/", frames_per_scan=2, samples=4)  # doctest: +SKIP
    """
    from sunlit.pipelines.dataset import make_dataset as run
    req = _options.DatasetMakeRequest(scans=scans, objects=objects, output=output, jobs=jobs, ray=ray,
                                      progress=progress, options=_options.DatasetOptions.of(**options))
    return run(req.scans, req.objects, req.output, req.options, jobs=req.jobs, ray=req.ray, progress=req.progress,
               run=_run(req))


def check_dataset(folder, *, limit: int | None = None, progress: bool = False) -> dict:
    """Check every file of a BOP dataset (`sunlit dataset check`): sizes, ids, counts,
    boxes, the posed models against the masks and the depth, the COCO file.

    Parameters
    ----------
    folder : path
        The dataset folder.
    limit : int, optional
        Check only the first ``limit`` images of each chunk.
    progress : bool
        A progress bar on stderr.

    Returns
    -------
    dict, the report; ``problems`` lists what is wrong (empty: the dataset is sound).

    Examples
    --------
    >>> sunlit.check_dataset("dataset/")["problems"]                     # doctest: +SKIP
    []
    """
    from sunlit.pipelines.dataset import check_dataset as run
    req = _options.DatasetCheckRequest(dir=folder, limit=limit, progress=progress)
    return run(req.dir, limit=req.limit, progress=req.progress)


@_with_options(_options.DATASET_SHOW, skip=("dir", "output"))
def show_dataset(folder, output, **options):
    """A contact sheet of a dataset's first images (`sunlit dataset show`): each visible
    mask tinted, its box and the model's axes projected with its pose; writes ``output``.

    Parameters
    ----------
    folder : path
        The dataset folder.
    output : path
        The sheet (.png / .jpg).

    Other Parameters
    ----------------
    {options}

    Returns
    -------
    pathlib.Path, the sheet written.

    Examples
    --------
    >>> sunlit.show_dataset("dataset/", "sheet.png", count=8)            # doctest: +SKIP
    PosixPath('sheet.png')
    """
    from sunlit.io.images import write_picture
    from sunlit.pipelines.dataset import draw_dataset
    req = _options.DatasetShowRequest.of(dir=folder, output=output, **options)
    write_picture(req.output, draw_dataset(req.dir, count=req.count, columns=req.columns, width=req.width))
    return req.output


@_with_options(_options.BENCH_MAKE, skip=("out",))
@_recorded
def make_benchmark(out, *, progress: bool = False, **options) -> dict:
    """Render benchmark cases with their ground truth (`sunlit bench make`); an
    interrupted run resumes.

    Parameters
    ----------
    out : path
        The benchmark folder to create or extend.
    progress : bool
        A progress bar on stderr.

    Other Parameters
    ----------------
    {options}

    Returns
    -------
    dict, the summary (cases made and kept, identity-check failures).

    Examples
    --------
    >>> sunlit.make_benchmark("bench/", cases=2, kind="outdoor", res=128)   # doctest: +SKIP
    """
    req = _options.BenchMakeRequest.of(out=out, **options)
    if req.kind == "scan":
        if req.probe_sun:
            from sunlit.errors import ParameterError
            raise ParameterError("--probe-sun: scan cases have no envmap to draw the sun in")
        from sunlit.bench.scans import make_scan_benchmark
        return _with_run(req, make_scan_benchmark(req.out, req.cases, seed=req.seed, res=req.res,
                                                  samples=req.samples, frames=req.frames, progress=progress))
    if req.kind == "real":
        from sunlit.bench.real import make_real_benchmark
        return _with_run(req, make_real_benchmark(req.out, req.photos))
    from sunlit.bench.make import make_benchmark as make
    record = _run(req)                          # the summary's and each new case.json's
    summary = make(req.out, req.cases, seed=req.seed, kind=req.kind, res=req.res, samples=req.samples,
                   meshes_dir=req.meshes, progress=progress, probe_sun=req.probe_sun, profile=req.profile,
                   views=req.views, run=record)
    return {**summary, "run": record}


@_with_options(_options.BENCH_RUN, skip=("dir",))
@_recorded
def run_benchmark(folder, *, progress: bool = False, **options) -> dict:
    """Score a method on benchmark cases (`sunlit bench run`): SSIM / MSE of the object,
    shadows, the sun's error, timings; writes ``FOLDER/results/METHOD-MODE[-TAG]/``.

    Parameters
    ----------
    folder : path
        The benchmark folder (made by :func:`make_benchmark`).
    progress : bool
        A progress bar on stderr.

    Other Parameters
    ----------------
    {options}

    Returns
    -------
    dict, the summary (means over the cases, failures, where the tables are).

    Examples
    --------
    >>> sunlit.run_benchmark("bench/", method="outdoor", mode="image", shadows="texture")  # doctest: +SKIP
    """
    req = _options.BenchRunRequest.of(dir=folder, **options)
    from sunlit.bench.real import is_real_benchmark
    if req.kind == "real" or (req.kind is None and is_real_benchmark(req.dir)):
        from sunlit.bench.real import run_real_benchmark
        from sunlit.io.run_record import run_record
        return run_real_benchmark(req.dir, limit=req.limit, jobs=req.jobs, progress=progress,
                                  samples=req.samples if req.render else None, run=run_record(options=req))
    if req.method == "lights":
        from sunlit.bench.scans import run_scan_benchmark
        return run_scan_benchmark(req.dir, limit=req.limit, progress=progress)
    from sunlit.bench.run import run_benchmark as run
    from sunlit.io.run_record import run_record
    record = run_record(options=req)                    # its inputs: the cases' scene files (not the results)
    return run(req.dir, req.method, req.mode, samples=req.samples, limit=req.limit, jobs=req.jobs, fresh=req.fresh,
               progress=progress, options=req.options, tag=req.tag, run=record, probe=req.probe)


# ---------------------------------------------------------------------------
# The demo and the studio
# ---------------------------------------------------------------------------


@_with_options(_options.DEMO)
@_recorded
def demo(*, progress: bool = False, **options) -> dict:
    """Render the bundled sunlit courtyard and insert the bunny into it (`sunlit demo`),
    beside a fully path-traced ground truth.

    Parameters
    ----------
    progress : bool
        A samples bar on stderr while path tracing.

    Other Parameters
    ----------------
    {options}

    Returns
    -------
    dict, the summary (files written, the object's SSIM and MSE against the truth).

    Examples
    --------
    >>> sunlit.demo(output="sunlit-demo", size=160, samples=8)["object_ssim"]   # doctest: +SKIP
    """
    from sunlit.bench.demo import run_demo
    req = _options.DemoRequest.of(**options)
    return _with_run(req, run_demo(req.output, size=req.size, samples=req.samples, ground_truth=req.ground_truth,
                                   progress=progress))


@_with_options(_options.STUDIO)
def serve_studio(target=None, **options) -> int:
    """Serve the studio, the insertion workflow in the browser (`sunlit studio`),
    until Ctrl-C.

    Parameters
    ----------
    target : path, optional
        The photo or scene folder to open first (default: the bundled example).

    Other Parameters
    ----------------
    {options}

    Returns
    -------
    int, 0 once stopped.

    Examples
    --------
    >>> sunlit.serve_studio("photo.jpg", port=8800)                      # doctest: +SKIP
    """
    from sunlit.studio.app import serve
    req = _options.StudioRequest.of(target=target, **options)
    return serve(req.target, host=req.host, port=req.port, root=req.root, out=req.out, max_upload=req.max_upload)


# ---------------------------------------------------------------------------
# Scenes and rendering
# ---------------------------------------------------------------------------


def load_scene(path=None, image=None, max_size=None):
    """A scene folder (SPEC) as a :class:`sunlit.io.scene_folder.SceneFolder`
    of linear float32 arrays, every file checked.

    Parameters
    ----------
    path : path, optional
        The scene folder.
    image : path, optional
        The photo (default: the folder's).
    max_size : int, optional
        Work at a long side of at most this many pixels.

    Examples
    --------
    >>> sunlit.load_scene("my_scene/").image.shape                      # doctest: +SKIP
    (384, 512, 3)
    """
    from sunlit.io.scene_folder import load_scene_folder
    return load_scene_folder(path, image=image, max_size=max_size)


def __getattr__(name):
    # ``sunlit.render`` is the rendering package, and it is callable:
    # ``sunlit.render(scene)`` renders a sunlit.scene.Scene (sunlit/render/__init__.py).
    if name == "render":
        from importlib import import_module
        return import_module("sunlit.render")
    raise AttributeError(f"module 'sunlit' has no attribute {name!r}")


__all__ = ["METHODS", "__version__", "animate", "calibrate", "check_dataset", "decompose", "demo", "edit",
           "estimate_sun", "insert", "intrinsics", "lights", "load_scene", "make_benchmark", "make_dataset", "render",
           "run_benchmark", "run_insertion", "serve_studio", "show_dataset"]
