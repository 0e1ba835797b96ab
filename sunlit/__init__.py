"""sunlit: estimate how a photographed scene is lit and insert virtual objects
into it with consistent shadows.

The facade (what the command line does, from Python in as many steps)::

    import sunlit
    record = sunlit.insert("photo.jpg", object="chair.glb", at=(412, 388), height=0.9,
                           output="out.png", scene="my_scene/", samples=32)
    sun = sunlit.estimate_sun(scene="my_scene/")            # the `sunlit sun` record
    lamps = sunlit.lights("scan/", "lights.json")            # the `sunlit lights` file
    summary = sunlit.make_dataset("scans/", "models/", "dataset/", frames_per_scan=50, jobs=2)  # BOP
    folder = sunlit.load_scene("my_scene/")                  # a SceneFolder (linear arrays)
    result = sunlit.render(description)                      # a sunlit.scene.Scene -> RenderResult

Packages (README "Layout"): ``io`` (images, EXR, scene folders, outputs),
``geometry`` (camera, planes, homographies, placement, layouts), ``lighting``
(envmaps, spherical harmonics, sunlight maps, sun and sky estimation, the
outdoor solve), ``scene`` (the renderer-agnostic description), ``render``
(Blender Cycles; ``sunlit.render.cycles`` is the only module importing
``bpy``), ``compositing``, ``estimation`` (photo-only completion), ``options``
(the request groups), ``pipelines`` (one module per paper's method) and
``bench``. Importing ``sunlit`` loads none of them.
"""

__version__ = "0.1.0"

METHODS = ("projective", "outdoor", "envmap", "texture")


def insert(image=None, *, object, at, height, output, scene=None, method: str = "projective", **options) -> dict:
    """Insert ``object`` (a mesh file) into a photo; writes ``output``,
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
    **options
        Any field of the option groups in :mod:`sunlit.options`, by name:
        ``samples``, ``seed``, ``up_axis``, ``rotate_deg``, ``material``,
        ``sun_dir``, ``camera_height``, ``sun_lines``, ``max_size``, ...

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
    from sunlit.errors import ParameterError
    from sunlit.options import InsertRequest, PlacementOptions
    if method not in METHODS:
        raise ParameterError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    req = InsertRequest(PlacementOptions(mesh=object, at=at, height=height), output=output, image=image,
                        scene_dir=scene).replace(**options)
    if method in ("projective", "outdoor"):
        from importlib import import_module
        return import_module(f"sunlit.pipelines.{method}").insert(req)
    from sunlit.pipelines import baselines
    return (baselines.insert_envmap if method == "envmap" else baselines.insert_texture)(req)


def estimate_sun(scene, image=None, at=None, refine: bool = True, overlay=None, max_size=None) -> dict:
    """The sun direction from the shadows of a scene folder (with camera,
    depth, normals and shading): the ``sunlit sun`` record (``sun_direction``
    towards the sun in camera space, the estimator used, the shadow edges);
    ``overlay`` writes the picture of the edges."""
    from sunlit.pipelines.sun import estimate_sun_cli
    return estimate_sun_cli(image, scene, at=at, refine=refine, overlay=overlay, max_size=max_size)


def lights(source, output, overlay=None, panorama_out=None, response=None, max_lights: int = 16,
           panorama_width: int = 1024, progress: bool = False) -> dict:
    """Light sources of a scan folder or an HDR panorama (`sunlit lights`); writes the lights
    file ``output`` (and the optional overlay / panorama) and returns it as a dict.

    Examples
    --------
    >>> sunlit.lights("room.hdr", "lights.json")["lights"][0]["direction"]   # doctest: +SKIP
    """
    from sunlit.pipelines.lights import lights_cli
    return lights_cli(source, output, overlay=overlay, panorama_out=panorama_out, response=response,
                      max_lights=max_lights, panorama_width=panorama_width, progress=progress)


def make_dataset(scans, objects, output, jobs: int = 1, ray: str | None = None, progress: bool = False,
                 **options) -> dict:
    """`sunlit dataset make`: a BOP dataset of objects dropped into the scans of ``scans``
    (``options``: the fields of :class:`sunlit.pipelines.dataset.DatasetOptions`, e.g.
    ``frames_per_scan``, ``objects_min``, ``objects_max``, ``seed``, ``lights``, ``samples``,
    ``threads``); resumes a partly made ``output``. Returns the summary the command prints."""
    from sunlit.pipelines.dataset import DatasetOptions
    from sunlit.pipelines.dataset import make_dataset as _make
    return _make(scans, objects, output, DatasetOptions(**options), jobs=jobs, ray=ray, progress=progress,
                 say=lambda msg: None)


def load_scene(path=None, image=None, max_size=None):
    """A scene folder (SPEC) as a :class:`sunlit.io.scene_folder.SceneFolder`
    of linear float32 arrays, every file checked."""
    from sunlit.io.scene_folder import load_scene_folder
    return load_scene_folder(path, image=image, max_size=max_size)


def __getattr__(name):
    # ``sunlit.render`` is the rendering package, and it is callable:
    # ``sunlit.render(scene)`` renders a sunlit.scene.Scene (sunlit/render/__init__.py).
    if name == "render":
        from importlib import import_module
        return import_module("sunlit.render")
    raise AttributeError(f"module 'sunlit' has no attribute {name!r}")


__all__ = ["METHODS", "__version__", "estimate_sun", "insert", "lights", "load_scene", "make_dataset", "render"]
