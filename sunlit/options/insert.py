"""The insertion's options (``sunlit insert``, ``sunlit animate``, ``sunlit.insert``,
the studio), each defined once as an :class:`~sunlit.options.schema.Option`, and
the groups the pipelines receive, generated from them:

- :class:`PlacementOptions`   the object: mesh, pixel, height, up axis, turn, material
- :class:`RenderOptions`      samples, seed, denoising, threads, compositing form
- :class:`EstimationOptions`  the projective method's estimation switches
- :class:`PhotoOptions`       photo-only estimation (camera, layout, decomposition)
- :class:`OutdoorOptions`     the outdoor method's inputs (sun lines, scribbles, strokes)
- :class:`InsertRequest`      the photo / scene folder, the output and the groups
- :class:`AnimateRequest`     an animation: the same groups plus the keyframed path

:func:`insert_request` and :func:`animate_request` build them from keyword
arguments (what ``sunlit.insert(**options)``, the command line and the studio
give), refusing an option the chosen method ignores. Checks that need the
data (the pixel inside the image, the maps' sizes) are made once where the
data is loaded: :func:`sunlit.validate.check_pixel` and
:func:`sunlit.io.scene_folder.load_scene_folder`.
"""
from __future__ import annotations

import dataclasses

from sunlit.errors import ParameterError
from sunlit.options.schema import (
    Option,
    OptionGroup,
    choice_lower,
    direction,
    lines,
    number,
    numbers,
    options_by_key,
    same_value,
)
from sunlit.validate import MAX_MAGNITUDE, MAX_SAMPLES, MAX_SEED, MAX_SIZE_PX, MAX_THREADS, check_number, check_numbers

#: The insertion methods (``sunlit.insert(method=...)``; the command line offers the first two).
METHODS = ("projective", "outdoor", "envmap", "texture")
PROJECTIVE, OUTDOOR = ("projective",), ("outdoor",)
NEAR_FIELDS = ("none", "plane", "mesh", "room")
GROUPS = ("placement", "render", "estimation", "photo", "outdoor")
#: The command line's argument group of each option group.
SECTIONS = {"inputs": "inputs", "placement": "object", "material": "object", "render": "rendering",
            "estimation": "estimation", "photo": "photo-only estimation (what the scene folder lacks)",
            "outdoor": "outdoor method (--method outdoor)"}
#: Most frames an animation may have (checked before any work).
MAX_FRAMES = 10_000


# ---------------------------------------------------------------------------
# The options
# ---------------------------------------------------------------------------

# inputs and outputs (the request itself)
IMAGE = Option("image", kind="path", positional=True, section="inputs", type="Path | None",
               help="the photograph (PNG/JPEG sRGB, or EXR linear); default: the scene folder's image")
SCENE = Option("scene_dir", kind="path", flag="--scene", keyword="scene", metavar="DIR", section="inputs",
               type="Path | None", help="scene folder (SPEC layout)")
MAX_SIZE = Option("max_size", kind="int", metavar="PX", section="inputs", type="int | None",
                  check=number(16, MAX_SIZE_PX, integer=True),
                  help="work at a long side of at most PX pixels (large JPEGs are decoded reduced: bounds time "
                       "and memory)")
METHOD = Option("method", choices=("projective", "outdoor"), default="projective", type="str",
                help="projective: indoor projective-shading sunlight map; outdoor: legacy outdoor photo (sun + Perez "
                     "sky + surroundings solved from the photo, ground shadow matte cast onto the object, no "
                     "double shadows)")
OUTPUT = Option("output", kind="path", flag="--output", aliases=("-o",), required=True, type="Path", output=True,
                help="OUT.png | OUT.exr; also writes OUT.mask.png and OUT.json")
SAVE_ENVMAP = Option("save_envmap", kind="bool", default=False, methods=PROJECTIVE, type="bool",
                     help="also write OUT.envmap.exr, the environment map the object was lit with (camera space, "
                          "SPEC axes, after calibration; --method outdoor always writes it)")
BLEND = Option("blend", kind="path", metavar="FILE.blend", methods=("projective", "outdoor"), type="Path | None",
               output=True,
               help="also save the assembled Cycles scene (camera and photo, shadow-catcher plane, sunlight map, "
                    "envmap world, object, render settings and a compositor giving the composite, images packed) "
                    "as a .blend for Blender 5; rendering it there (F12) gives the composite")

# placement: the object
MESH = Option("mesh", kind="path", group="placement", flag="--object", aliases=("--mesh",), keyword="object",
              required=True, type="Path", help="mesh file: OBJ, PLY, STL, glTF or GLB")
AT = Option("at", kind="numbers", count=2, what="COL,ROW", group="placement", required=True, metavar="COL,ROW",
            type="tuple", check=numbers(2, "COL,ROW (pixels)"),
            help="pixel of the photo where the object stands (fractional values allowed: integers are pixel "
                 "centres)")
HEIGHT = Option("height", kind="float", group="placement", required=True, type="float",
                check=number(0, 1e6, lo_open=True), help="object height in scene units (metres)")
UP = Option("up_axis", flag="--up", choices=("y", "z"), default="y", group="placement", type="str",
            check=choice_lower(("y", "z")), help="the mesh's up axis")
ROTATE = Option("rotate_deg", kind="float", flag="--rotate", default=0.0, metavar="DEG", group="placement",
                type="float", check=number(-1e6, 1e6),
                help="turn about the up axis, counter-clockwise seen from above")
MATERIAL = Option("material", kind="any", flag="", group="placement", type="Material | None",
                  help="replaces the mesh's materials (a sunlit.scene.Material; or give albedo, roughness, "
                       "metallic, transmission)")
AT_NAME = Option("at_name", flag="", default="--at", group="placement", type="str",
                 help="what the user calls the pixel, for messages (\"keyframe 0 'at'\")")
# material: composed into placement.material
ALBEDO = Option("albedo", kind="numbers", count=3, what="R,G,B", metavar="R,G,B", group="material",
                type="tuple | None", check=numbers(3, "R,G,B"),
                help="override the mesh's materials: linear base colour")
ROUGHNESS = Option("roughness", kind="float", group="material", check=number(0, 1), type="float | None",
                   help="override: Principled roughness [0,1]")
METALLIC = Option("metallic", kind="float", group="material", check=number(0, 1), type="float | None",
                  help="override: metallic [0,1]")
TRANSMISSION = Option("transmission", kind="float", group="material", check=number(0, 1), type="float | None",
                      help="override: transmission [0,1] (glass)")

# render
SAMPLES = Option("samples", kind="int", default=64, group="render", type="int",
                 check=number(1, MAX_SAMPLES, integer=True), help="path-tracing samples per pixel")
SEED = Option("seed", kind="int", default=0, group="render", type="int", check=number(0, MAX_SEED, integer=True),
              help="render seed")
DENOISE = Option("denoise", kind="bool", default=True, flag="--no-denoise", group="render", type="bool",
                 help="turn OpenImageDenoise off")
DENOISE_QUALITY = Option("denoise_quality", choices=("high", "fast"), default="high", group="render", type="str",
                         help="OpenImageDenoise quality: fast (its fast prefilter and mode) is quicker, "
                              "for previews")
FULL_FRAME = Option("full_frame", kind="bool", default=False, group="render", type="bool",
                    help="path-trace every pixel (by default only the region the object, its shadow and the light "
                         "it bounces can change; the rest of the composite is the photo)")
ADAPTIVE_THRESHOLD = Option("adaptive_threshold", kind="float", default=0.0, metavar="T", group="render",
                            type="float", check=number(0, 1),
                            help="Cycles adaptive sampling: a pixel stops once its noise is below T (0: off)")
DEVICE = Option("device", choices=("auto", "cpu", "gpu"), default="auto", group="render", type="str",
                help="where Cycles runs: auto takes a GPU (OptiX, CUDA, HIP) when one is found, else the CPU")
COMPOSITE = Option("composite", choices=("ratio", "additive"), default="ratio", group="render", methods=PROJECTIVE,
                   type="str",
                   help="ratio: photo x (plane with / without object), one render with Cycles' shadow catcher "
                        "(outdoor paper Eq. 18-19); additive: Debevec's photo + (with - without), two renders")
NEAR_FIELD = Option("near_field", choices=NEAR_FIELDS, default="room", group="render",
                    methods=("projective", "outdoor"), type="str",
                    help="what reflections and refractions in the object see besides the envmap and the lit plane: "
                         "plane = also the photo on the plane beyond the patch the sunlight map lights; mesh = also "
                         "the visible scene meshed from the depth map, textured with the photo; room = also a box "
                         "fitted to the room around that mesh, its walls showing the envmap with the room's "
                         "parallax (indoor method; outdoors room means plane, which measured best there)")
SHADOW_RECEIVERS = Option("shadow_receivers", choices=("depth", "plane"), default="depth", group="render",
                          methods=PROJECTIVE, type="str",
                          help="what receives the object's shadow: depth = the plane and the real surfaces the depth "
                               "map shows around the object (a wall behind it, a step), as shadow catchers (the ratio "
                               "composite); plane = the proxy plane alone")
THREADS = Option("threads", kind="int", default=0, flag="", group="render", type="int",
                 check=number(0, MAX_THREADS, integer=True), help="render threads, 0 = every core")
PROGRESS = Option("progress", kind="bool", default=False, flag="", group="render", type="bool",
                  help="a samples bar on stderr while path tracing")

# estimation (the projective method's, and the sun every method may be given)
SUN_DIR = Option("sun_dir", kind="numbers", count=3, what="X,Y,Z", metavar="X,Y,Z", group="estimation",
                 type="tuple | None", check=direction,
                 help="sun direction in camera space (towards the sun); overrides lighting.json")
SUN_LINES = Option("sun_lines", kind="lines", group="estimation", methods=("projective", "envmap", "texture"),
                   metavar="X1,Y1,X2,Y2;X3,Y3,X4,Y4", type="tuple | None", check=lines(),
                   help="the sun from lines in photo pixels, one meaning per method. --method projective: one or "
                        "more lines, each from a point on an occluder (a window corner, a table corner) to the point "
                        "where its shadow falls, both on surfaces the depth map has (the directions are averaged; "
                        "their spread is recorded).")
SHADOW_REFINE = Option("shadow_refine", choices=("auto", "global", "none"), default="auto", group="estimation",
                       methods=PROJECTIVE, type="str",
                       help="shadow refinement step 1: match the virtual shadow's darkness to the real shadows nearby "
                            "(auto: only when the envmap is estimated)")
CALIBRATE_ENVMAP = Option("calibrate_envmap", kind="bool", default=True, flag="--no-envmap-calibration",
                          group="estimation", methods=PROJECTIVE, type="bool",
                          help="use a given envmap as it is (by default it is scaled so its shading on the plane "
                               "equals the photo's environment shading next to the object)")
NO_SUN = Option("no_sun", kind="bool", default=False, group="estimation", methods=("projective", "outdoor"),
                type="bool",
                help="the photo has no direct sun (overcast, or the object stands in shade): light the object by "
                     "the environment alone, with its soft contact shadow (also what happens when no sun is found "
                     "in the photo)")
SUN_SIDE = Option("sun_side", choices=("left", "right"), group="estimation", methods=("projective", "outdoor"),
                  type="str | None",
                  help="when the estimate is uncertain: its best hypothesis (the estimate or a rival) with the sun "
                       "on this side of the view")
UNSEEN_FILL = Option("unseen_fill", choices=("room", "mean"), default="room", group="estimation",
                     methods=PROJECTIVE, type="str",
                     help="without envmap.exr: the directions the photo does not show take the room completed as a "
                          "box (with the window the sun came through, when out of view) or the mean of those it "
                          "shows")
LIGHTS = Option("lights", kind="path", metavar="lights.json", group="estimation", type="Path | None",
                help="a lights file from `sunlit lights`: its point lights (position, colour, power) join the "
                     "render, their pixels are taken out of the envmap so they do not count twice, and its sun "
                     "direction is used when none is given. A scan's file is in the scan's world frame: the scene's "
                     "camera.json then needs world_to_camera")
LIGHTS_EXPOSURE = Option("lights_exposure", kind="float", metavar="T", group="estimation", type="float | None",
                         check=number(0, 1e9, lo_open=True),
                         help="the photo's exposure in the lights file's units (default: the file's exposure of the "
                              "frame with the photo's file name, else 1)")
DIFFUSION_MODEL = Option("diffusion_model", kind="path", metavar="DIR", group="estimation", methods=PROJECTIVE,
                         type="Path | None",
                         help="shadow refinement step 2: a local diffusers inpainting model folder (needs diffusers "
                              "+ torch; nothing is downloaded)")


#: The smallest focal length in pixels ``--K`` takes (a field of view of nearly 180 degrees even in a
#: 16-pixel image); a smaller one overflows the calibration.
MIN_FOCAL_PX = 0.01


def check_K(label, value) -> tuple:
    K = check_numbers(label, value, 4, "FX,FY,CX,CY (pixels)", MAX_MAGNITUDE)
    if not (MIN_FOCAL_PX <= K[0] < MAX_MAGNITUDE and MIN_FOCAL_PX <= K[1] < MAX_MAGNITUDE):
        raise ParameterError(f"{label} focal lengths must be positive (at least {MIN_FOCAL_PX:g} and under "
                             f"{MAX_MAGNITUDE:g} pixels), got {K[0]:g}, {K[1]:g}")
    return K


def check_height_refs(label, value) -> tuple:
    refs = []
    for i, r in enumerate(value, 1):
        r = check_numbers(f"{label} (reference {i})", r, 5, "FOOT_X,FOOT_Y,TOP_X,TOP_Y,METRES", MAX_MAGNITUDE)
        check_number(f"{label} (reference {i}) height", r[4], 0, 1e6, lo_open=True)
        refs.append(tuple(r))
    if not refs:
        raise ParameterError(f"{label}: give at least one reference FOOT_X,FOOT_Y,TOP_X,TOP_Y,METRES")
    return tuple(refs)


# photo: photo-only estimation
FSPY_CAMERA = Option("camera", kind="path", metavar="FILE.fspy", group="photo", type="Path | None",
                     help="the camera matched in fSpy (its .fspy project, for this photo): focal length, principal "
                          "point, rotation (fSpy's +Z up) and, with a reference distance, the camera height - "
                          "instead of the automatic calibration")
FOV = Option("fov_deg", kind="float", flag="--fov", metavar="DEG", group="photo", type="float | None",
             check=number(1, 179, lo_open=True, hi_open=True),
             help="horizontal field of view, when camera.json is absent (otherwise from vanishing points)")
K = Option("K", kind="numbers", count=4, what="FX,FY,CX,CY", metavar="FX,FY,CX,CY", group="photo",
           type="tuple | None", check=check_K, help="intrinsics in pixels of the photo, when camera.json is absent")
CAMERA_HEIGHT = Option("camera_height", kind="float", metavar="M", group="photo", type="float | None",
                       check=number(0, 1e6, lo_open=True),
                       help="photo-only scale: the camera's height above the floor in scene units (default: "
                            "estimated - eye level 1.6 m, the ceiling when the layout sees it, --height-refs)")
HEIGHT_REFS = Option("height_refs", kind="refs", metavar="FX,FY,TX,TY,M[;...]", group="photo", type="tuple | None",
                     check=check_height_refs,
                     help="photo-only scale from vertical edges of known height, in photo pixels: each the foot "
                          "where the edge meets the floor, its top straight above, and its height in metres (a door "
                          "2.0, a table 0.75); several are combined, the record has each")
PLANE_NORMAL = Option("plane_normal", kind="numbers", count=3, what="X,Y,Z", metavar="X,Y,Z", group="photo",
                      type="tuple | None", check=direction,
                      help="normal of the surface at --at (camera space), instead of normal.exr or the estimated "
                           "layout (e.g. a table top); outdoors on the ground layout it is the ground's normal "
                           "and so the up and the horizon, instead of the vanishing points'")
DEPTH_MODEL = Option("depth_model", kind="path", metavar="FILE", group="photo", type="Path | None",
                     help="optional learned depth (and normal) estimator: a local TorchScript file (see "
                          "sunlit.adapters) instead of the classical layout")
INTRINSICS_MODEL = Option("intrinsics_model", kind="path", metavar="FILE", group="photo", type="Path | None",
                          help="optional learned albedo/shading estimator: a local TorchScript file instead of the "
                               "classical decomposition")
DECOMPOSITION = Option("decomposition", choices=("sun_matte", "retinex"), default="sun_matte", group="photo",
                       type="str",
                       help="photo-only intrinsic layers when shading.exr is absent: sun matte (sun patches matted, "
                            "sun/shadow ratio measured) or plain Retinex")
LAYOUT = Option("layout", choices=("box", "ground"), group="photo", type="str | None",
                help="photo-only geometry: a room box or the ground plane alone (default: box for projective, "
                     "ground for outdoor)")
WALL_LINES = Option("wall_lines", kind="lines", metavar="X1,Y1,X2,Y2[;...]", group="photo", type="tuple | None",
                    check=lines(),
                    help="photo-only ground layout: lines on the ground (photo pixels) where vertical planes - "
                         "walls, fences, facades - stand on it (§2.2's coarse geometry)")

# outdoor: the outdoor method's inputs
OUTDOOR_SUN_LINES = Option("sun_lines", kind="lines", count=2, group="outdoor", methods=OUTDOOR,
                           metavar="X1,Y1,X2,Y2;X3,Y3,X4,Y4", type="tuple | None", check=lines(2),
                           help="--method outdoor (and sunlit animate): exactly two lines in photo pixels, a "
                                "vertical object from its base to its top and its shadow on the ground from the "
                                "same base to the shadow's tip.")
SUN_SCRIBBLES = Option("sun_scribbles", kind="path", metavar="IMAGE", group="outdoor", methods=OUTDOOR,
                       type="Path | None",
                       help="image the photo's size, non-black where the ground is sunlit (with --shadow-scribbles: "
                            "the shadow matte by closed-form matting)")
SHADOW_SCRIBBLES = Option("shadow_scribbles", kind="path", metavar="IMAGE", group="outdoor", methods=OUTDOOR,
                          type="Path | None", help="image the photo's size, non-black where the ground is in shadow")
MATERIAL_STROKES = Option("material_strokes", kind="path", metavar="IMAGE", group="outdoor", methods=OUTDOOR,
                          type="Path | None",
                          help="image the photo's size on black, one colour per material, each stroke over lit and "
                               "shadowed pixels of that material (default: materials grouped automatically from the "
                               "albedo)")
SHADOWS = Option("shadows", choices=("sunlight_map", "texture"), default="sunlight_map", group="outdoor",
                 methods=OUTDOOR, type="str",
                 help="real shadows on the object: sunlight_map (the ground matte projected by a light; right for "
                      "glossy and glass objects) or texture (Eq. 17, the matte mapped onto the surface; two renders)")
MIN_INV_RHO = Option("min_inv_rho", kind="float", metavar="K", group="outdoor", methods=OUTDOOR,
                     type="float | None", check=number(1, 1e6),
                     help="bound 1/albedo >= K in the illumination solve (default 1 when sky is visible, else the "
                          "paper's 5)")
PLANE_PHOTO = Option("plane_reflects_photo", kind="bool", default=False, flag="--plane-photo", group="outdoor",
                     methods=OUTDOOR, type="bool",
                     help="reflections and refractions in the object see the photo's ground instead of the proxy "
                          "plane lit by the estimate (better for metal and glass, slightly worse for diffuse and "
                          "glossy objects on the benchmark)")
SKY_SUN = Option("sky_sun", kind="bool", default=True, flag="--no-sky-sun", group="outdoor", methods=OUTDOOR,
                 type="bool",
                 help="automatic sun from the shadows alone (by default the visible sky's Perez fit weighs in, "
                      "Lalonde et al.)")
SPECULAR = Option("specular", kind="bool", default=False, group="outdoor", methods=OUTDOOR, type="bool",
                  help="glossy ground (wet asphalt, polished stone): after the diffuse solve, alternate the material "
                       "(Eq. 15) and illumination (Eq. 16) updates on the strokes' box")
SPECULAR_EXPONENT = Option("specular_exponent", kind="float", metavar="ALPHA", group="outdoor", methods=OUTDOOR,
                           type="float | None", check=number(0, 1e4, lo_open=True),
                           help="the constant Phong exponent of --specular (default 20)")

# animate
PATH = Option("path", kind="path", required=True, metavar="keyframes.json", type="object",
              check=lambda label, value: value,
              help="the keyframed path")
JOBS = Option("jobs", kind="int", default=0, type="int", check=number(0, 256, integer=True),
              help="frames rendered at once, in separate processes (0: min(4, cores))")
ANIMATION_OUTPUT = OUTPUT.but(help="OUT.mp4 (H.264, needs imageio-ffmpeg) or a new/empty folder for "
                                   "frame_00000.png ...; also writes OUT.json / FOLDER/animation.json")

PLACEMENT = (MESH, AT, HEIGHT, UP, ROTATE, MATERIAL, AT_NAME)
MATERIAL_PARTS = (ALBEDO, ROUGHNESS, METALLIC, TRANSMISSION)
RENDER = (SAMPLES, SEED, DENOISE, DENOISE_QUALITY, FULL_FRAME, ADAPTIVE_THRESHOLD, DEVICE, COMPOSITE, NEAR_FIELD,
          SHADOW_RECEIVERS, THREADS, PROGRESS)
ESTIMATION = (SUN_DIR, SUN_LINES, NO_SUN, SHADOW_REFINE, CALIBRATE_ENVMAP, SUN_SIDE, UNSEEN_FILL, LIGHTS,
              LIGHTS_EXPOSURE, DIFFUSION_MODEL)
PHOTO = (FSPY_CAMERA, FOV, K, CAMERA_HEIGHT, HEIGHT_REFS, PLANE_NORMAL, DEPTH_MODEL, INTRINSICS_MODEL, DECOMPOSITION,
         LAYOUT, WALL_LINES)
OUTDOOR_OPTIONS = (OUTDOOR_SUN_LINES, SUN_SCRIBBLES, SHADOW_SCRIBBLES, MATERIAL_STROKES, SHADOWS, MIN_INV_RHO,
                   PLANE_PHOTO, SKY_SUN, SPECULAR, SPECULAR_EXPONENT)

#: ``sunlit insert``'s options in the command line's order (its --help).
INSERT = (IMAGE, SCENE, MAX_SIZE, METHOD, MESH, AT, HEIGHT, UP, ROTATE, *MATERIAL_PARTS,
          *[o for o in RENDER if o.cli], *[o for o in ESTIMATION], *PHOTO, *OUTDOOR_OPTIONS,
          OUTPUT, SAVE_ENVMAP, BLEND)
#: ``sunlit animate``'s options in the command line's order (the outdoor method's).
ANIMATE = (IMAGE, SCENE, MAX_SIZE, PATH, MESH, HEIGHT, UP, *MATERIAL_PARTS,
           *[o.but(default=32) if o is SAMPLES else o for o in RENDER if o.cli and o.applies_to("outdoor")
             and o.name != "near_field"], SUN_DIR, *PHOTO, *OUTDOOR_OPTIONS, JOBS, ANIMATION_OUTPUT)
#: What ``sunlit.insert(**options)`` takes: every option of the groups and the request, by keyword
#: (``object``, ``at``, ``height``, ``output``, ``image``, ``scene`` and ``method`` are its own parameters).
INSERT_KEYWORDS = (IMAGE, SCENE, MAX_SIZE, *PLACEMENT, *MATERIAL_PARTS, *RENDER, *ESTIMATION, *PHOTO,
                   *OUTDOOR_OPTIONS, OUTPUT, SAVE_ENVMAP, BLEND)


# ---------------------------------------------------------------------------
# The groups the pipelines receive
# ---------------------------------------------------------------------------


class PlacementOptions(OptionGroup, options=PLACEMENT):
    """The object and where it stands (SPEC "Object insertion")."""

    def label(self, option):
        return self.at_name if option is AT else option.label

    @property
    def at_label(self) -> str:
        """The pixel as the user gave it, for messages: ``--at 412,388``."""
        return f"{self.at_name} {self.at[0]:g},{self.at[1]:g}"


class RenderOptions(OptionGroup, options=RENDER):
    """How the insertion is path-traced and composited."""


class EstimationOptions(OptionGroup, options=ESTIMATION):
    """What the projective method estimates, and how (and the sun any method may be given)."""

    def validate(self):
        if self.sun_side is not None and (self.sun_dir is not None or self.sun_lines is not None):
            raise ParameterError("--sun-side picks among the estimate's hypotheses; give it without "
                                 "--sun-dir / --sun-lines")
        if self.sun_lines is not None and self.sun_dir is not None:
            raise ParameterError("give --sun-dir or --sun-lines, not both")
        if self.no_sun and (self.sun_dir is not None or self.sun_lines is not None or self.sun_side is not None):
            raise ParameterError("--no-sun lights the object without a sun; leave out --sun-dir, --sun-lines and "
                                 "--sun-side")


class PhotoOptions(OptionGroup, options=PHOTO):
    """Photo-only estimation of what a scene folder lacks."""

    def validate(self):
        if self.height_refs is not None and self.camera_height is not None:
            raise ParameterError("give --camera-height or --height-refs, not both")
        if self.fov_deg is not None and self.K is not None:
            raise ParameterError("give --fov or --K, not both")
        if self.camera is not None and (self.fov_deg is not None or self.K is not None):
            raise ParameterError("--camera FILE.fspy gives the focal length: leave out --fov and --K")

    def K_matrix(self, scale: float = 1.0):
        """``--K`` as a 3x3 matrix for an image scaled by ``scale``, or None."""
        if self.K is None:
            return None
        import numpy as np
        fx, fy, cx, cy = self.K
        return np.array([[fx * scale, 0, cx * scale], [0, fy * scale, cy * scale], [0, 0, 1.0]])


class OutdoorOptions(OptionGroup, options=OUTDOOR_OPTIONS):
    """The outdoor method's user inputs and switches (outdoor paper)."""

    def validate(self):
        if (self.sun_scribbles is None) != (self.shadow_scribbles is None):
            raise ParameterError("give both --sun-scribbles and --shadow-scribbles (sunlit and shadowed pixels)")


def _group(name: str, cls, factory=None, required: bool = False) -> Option:
    return Option(name, kind="group", flag="", type=cls.__name__, factory=None if required else (factory or cls),
                  required=required, help=f"the {name} options (:class:`{cls.__name__}`)")


class InsertRequest(OptionGroup, options=(
        _group("placement", PlacementOptions, required=True), OUTPUT, IMAGE, SCENE, MAX_SIZE,
        _group("render", RenderOptions), _group("estimation", EstimationOptions), _group("photo", PhotoOptions),
        _group("outdoor", OutdoorOptions), BLEND, SAVE_ENVMAP)):
    """One insertion: the photo and/or scene folder, the output, the groups.

    ``output`` is ``OUT.png|.jpg|.exr``; ``OUT.mask.png`` and ``OUT.json``
    (and the outdoor method's ``OUT.envmap.exr``, ``OUT.matte.png``) are
    written beside it, all or none. ``max_size`` downscales the photo (and
    every map) so its long side is at most that many pixels, decoding large
    photos reduced.
    """

    def validate(self):
        if self.image is None and self.scene_dir is None:
            raise ParameterError("give the photo (IMAGE) or --scene DIR")
        if self.estimation.sun_dir is not None and self.outdoor.sun_lines is not None:
            raise ParameterError("give --sun-dir or --sun-lines, not both")
        if self.estimation.no_sun and self.outdoor.sun_lines is not None:
            raise ParameterError("--no-sun lights the object without a sun; leave out --sun-lines")
        if self.estimation.sun_side is not None and self.outdoor.sun_lines is not None:
            raise ParameterError("--sun-side picks among the estimate's hypotheses; give it without "
                                 "--sun-dir / --sun-lines")
        if self.blend is not None:
            if self.blend.suffix.lower() != ".blend":
                raise ParameterError(f"--blend {self.blend}: the file must end in .blend")
            if self.render.composite != "ratio":
                raise ParameterError("--blend needs --composite ratio (the shadow catcher Blender re-renders)")
            if self.estimation.diffusion_model is not None:
                raise ParameterError("--blend cannot hold the diffusion inpainting; leave out --diffusion-model")
            if self.outdoor.shadows != "sunlight_map":
                raise ParameterError("--blend needs --shadows sunlight_map (one shadow-catcher render)")

    def replace(self, **options) -> InsertRequest:
        """A copy with options changed by field name, whichever group holds them
        (``req.replace(samples=16, shadow_refine="none")``; ``sun_lines``: the outdoor method's)."""
        top, groups = {}, {g: {} for g in GROUPS}
        names = {f.name: g for g in GROUPS for f in dataclasses.fields(getattr(self, g))}
        for k, v in options.items():
            if k in names:
                groups[names[k]][k] = v
            elif k in {f.name for f in dataclasses.fields(self)}:
                top[k] = v
            else:
                raise ParameterError(f"unknown insertion option {k!r}")
        changed = {g: dataclasses.replace(getattr(self, g), **kw) for g, kw in groups.items() if kw}
        return dataclasses.replace(self, **top, **changed)


class AnimateRequest(OptionGroup, options=(
        MESH, HEIGHT, PATH, ANIMATION_OUTPUT, IMAGE, SCENE, MAX_SIZE, UP, MATERIAL, JOBS,
        _group("render", RenderOptions, factory=lambda: RenderOptions(samples=32)),
        _group("estimation", EstimationOptions), _group("photo", PhotoOptions), _group("outdoor", OutdoorOptions))):
    """An animation (``sunlit animate``): the object, its keyframed path
    (``path``: the keyframes file, or already read keyframes) and the
    output (``OUT.mp4`` or a new folder of PNG frames)."""

    def validate(self):
        if self.image is None and self.scene_dir is None:
            raise ParameterError("give the photo (IMAGE) or --scene DIR")

    def insert_request(self, at, rotate_deg: float = 0.0, output=None, at_name: str = "keyframe 0 'at'"
                       ) -> InsertRequest:
        """The insertion of one frame (the object at pixel ``at``)."""
        return InsertRequest(PlacementOptions(mesh=self.mesh, at=at, height=self.height, up_axis=self.up_axis,
                                              rotate_deg=rotate_deg, material=self.material, at_name=at_name),
                             output=output or self.output.with_suffix(".png"), image=self.image,
                             scene_dir=self.scene_dir, max_size=self.max_size, render=self.render,
                             estimation=self.estimation, photo=self.photo, outdoor=self.outdoor)


# ---------------------------------------------------------------------------
# Requests from keyword arguments (the facade, the command line, the studio)
# ---------------------------------------------------------------------------


def ignored(option: Option, method: str) -> str:
    """The one line refusing ``option`` for ``method``."""
    return (f"{option.label} is an option of --method {' / '.join(option.methods)}; "
            f"--method {method} ignores it")


def _route(options: dict, method: str, table, what: str) -> tuple[dict, dict, dict]:
    """``options`` (by keyword) sorted into (request fields, {group: fields}, material parts),
    each keyword resolved to the option ``method`` reads; an unknown one, or one the method
    ignores given another value than its default, is refused."""
    by_key = options_by_key(table)
    top, groups, material = {}, {g: {} for g in GROUPS}, {}
    for k, v in options.items():
        candidates = by_key.get(k)
        if not candidates:
            raise ParameterError(f"unknown {what} option {k!r}")
        o = next((c for c in candidates if c.applies_to(method)), None)
        if o is None:
            if not same_value(v, candidates[0].default):
                raise ParameterError(ignored(candidates[0], method))
            continue
        if o.group == "material":
            if v is not None:
                material[o.name] = o.validate(v)
        elif o.group is None:
            top[o.name] = v
        else:
            groups[o.group][o.name] = v
    if material:
        if groups["placement"].get("material") is not None:
            raise ParameterError("give a material or --albedo / --roughness / --metallic / --transmission, not both")
        from sunlit.scene import Material
        if "albedo" in material:
            material["base_color"] = material.pop("albedo")
        groups["placement"]["material"] = Material(**material)
    return top, groups, material


def insert_request(method: str = "projective", **options) -> InsertRequest:
    """The :class:`InsertRequest` of ``options`` (the keywords of :data:`INSERT_KEYWORDS`:
    ``mesh`` is ``object``, ``scene_dir`` is ``scene``) for ``method``, every value checked.

    ``sun_lines`` means what ``method`` reads: the projective method's occluder -> shadow
    lines, or the outdoor method's two lines (object base -> top, base -> shadow tip).
    An option the method ignores is refused when it is not its default; so is an
    unknown one."""
    if method not in METHODS:
        raise ParameterError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    top, groups, _ = _route(options, method, INSERT_KEYWORDS, "insertion")
    return InsertRequest(PlacementOptions(**groups["placement"]), render=RenderOptions(**groups["render"]),
                         estimation=EstimationOptions(**groups["estimation"]), photo=PhotoOptions(**groups["photo"]),
                         outdoor=OutdoorOptions(**groups["outdoor"]), **top)


#: What ``sunlit.animate(**options)`` takes (the outdoor method's options and the animation's own).
ANIMATE_KEYWORDS = (IMAGE, SCENE, MAX_SIZE, PATH, ANIMATION_OUTPUT, JOBS, MESH, HEIGHT, UP, MATERIAL,
                    *MATERIAL_PARTS, *RENDER, *ESTIMATION, *PHOTO, *OUTDOOR_OPTIONS)


def animate_request(**options) -> AnimateRequest:
    """The :class:`AnimateRequest` of ``options`` (the keywords of :data:`ANIMATE_KEYWORDS`;
    the outdoor method's: an option it ignores is refused)."""
    top, groups, _ = _route(options, "outdoor", ANIMATE_KEYWORDS, "animation")
    placement = groups["placement"]
    render = {"samples": 32, **groups["render"]}
    return AnimateRequest(**placement, **top, render=RenderOptions(**render),
                          estimation=EstimationOptions(**groups["estimation"]), photo=PhotoOptions(**groups["photo"]),
                          outdoor=OutdoorOptions(**groups["outdoor"]))


__all__ = ["ANIMATE", "ANIMATE_KEYWORDS", "GROUPS", "INSERT", "INSERT_KEYWORDS", "MAX_FRAMES", "METHODS", "NEAR_FIELDS",
           "SECTIONS", "AnimateRequest", "EstimationOptions", "InsertRequest", "OutdoorOptions", "PhotoOptions",
           "PlacementOptions", "RenderOptions", "animate_request", "ignored", "insert_request"]
