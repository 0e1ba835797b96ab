"""The options of the other commands (``sun``, ``calibrate``, ``decompose``,
``intrinsics``, ``edit``, ``lights``, ``demo``, ``studio``), each defined once,
and their request classes: each checks its values when it is made, so a
Python caller of the facade gets the command line's messages (naming the flag)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from sunlit.errors import ParameterError
from sunlit.options.insert import (
    CAMERA_HEIGHT,
    FOV,
    FSPY_CAMERA,
    HEIGHT_REFS,
    IMAGE,
    METHOD,
    PHOTO,
    SCENE,
    SKY_SUN,
    K,
    PhotoOptions,
    ignored,
)
from sunlit.options.schema import Option, OptionGroup, number, number_text, numbers
from sunlit.validate import MAX_SAMPLES, MAX_SIZE_PX, MAX_THREADS, check_number, check_numbers

PHOTO_SECTION = {"photo": "photo-only estimation (what the scene folder lacks)"}
SHORT_MAX_SIZE = Option("max_size", kind="int", metavar="PX", type="int | None",
                        check=number(16, MAX_SIZE_PX, integer=True),
                        help="work at a long side of at most PX pixels")
PHOTO_ONLY_SCALE = (FSPY_CAMERA, FOV, K, CAMERA_HEIGHT, HEIGHT_REFS)
NO_PROGRESS = Option("progress", kind="bool", default=True, flag="--no-progress", type="bool",
                     help="no progress bars")


class _PhotoScale(OptionGroup):
    """A request holding the photo-only camera and scale options (:attr:`photo`)."""

    @property
    def photo(self) -> PhotoOptions:
        return PhotoOptions(camera=self.camera, fov_deg=self.fov_deg, K=self.K, camera_height=self.camera_height,
                            height_refs=self.height_refs)

    def validate(self):
        self.photo  # noqa: B018 - the options checked together (fov or K, camera height or references)


# ---------------------------------------------------------------------------
# sunlit sun
# ---------------------------------------------------------------------------

SUN_SCENE = SCENE.but(section=None,
                      help="scene folder (SPEC layout): camera.json, depth.exr, normal.exr, shading.exr and envmap.exr "
                           "are used when present; what it lacks is estimated from the photo as `sunlit insert` "
                           "does (the photo-only options below)")
SUN_IMAGE = IMAGE.but(section=None, help="the photograph (a bare photo works); default: the scene folder's image")
SUN_AT = Option("at", kind="numbers", count=2, what="COL,ROW", metavar="COL,ROW", type="tuple | None",
                check=numbers(2, "COL,ROW (pixels)"),
                help="a pixel on the receiving plane, the floor or the ground (default: the lowest-middle pixel "
                     "with depth; with a bare photo, the bottom middle of the photo)")
SUN_METHOD = METHOD.but(help="projective: the indoor list of estimators (the envmap, the visibility through the "
                             "depth, the opening out of view, the shading fits); outdoor: the outdoor list (the "
                             "occluders in view first, the visible sky alone last) and the estimate checked "
                             "against the sky, with a ground-plane layout for a bare photo")
REFINE = Option("refine", kind="bool", default=True, flag="--no-refine", type="bool",
                help="report the initial direction only")
SUN_SIDE = Option("sun_side", choices=("left", "right"), type="str | None",
                  help="the best hypothesis (the estimate or a rival) with the sun on this side of the view")
SUN_SKY = SKY_SUN.but(group=None, help="the sun from the shadows alone (by default the visible sky's Perez fit "
                                       "checks it, and gives it when the shadows do not)")
SUN_OVERLAY = Option("overlay", kind="path", flag="--output", aliases=("-o",), metavar="overlay.png",
                     type="Path | None", output=True, help="draw the edges and direction")
SUN_PHOTO = PHOTO
#: ``sunlit sun`` in the command line's order.
SUN = (SUN_IMAGE, SUN_SCENE, SUN_AT, SHORT_MAX_SIZE, SUN_METHOD, REFINE, SUN_SIDE, SUN_SKY, *SUN_PHOTO, SUN_OVERLAY)


class SunRequest(OptionGroup, options=(SUN_SCENE, SUN_IMAGE, SUN_AT, SHORT_MAX_SIZE, SUN_METHOD, REFINE, SUN_SIDE,
                                       SUN_SKY, *SUN_PHOTO, SUN_OVERLAY)):
    """``sunlit sun``: the sun direction from the shadows of a photo, a scene folder, or both (what the folder
    lacks is estimated from the photo, as for ``sunlit insert``)."""

    def validate(self):
        if self.image is None and self.scene_dir is None:
            raise ParameterError("give the photo (IMAGE) or --scene DIR")
        if self.method != "outdoor" and not self.sky_sun:
            raise ParameterError(ignored(SKY_SUN, self.method))
        self.photo  # noqa: B018 - the photo-only options checked together

    @property
    def photo(self) -> PhotoOptions:
        """The photo-only options (:class:`~sunlit.options.insert.PhotoOptions`)."""
        return PhotoOptions(**{o.name: getattr(self, o.name) for o in PHOTO})


# ---------------------------------------------------------------------------
# sunlit calibrate, sunlit decompose
# ---------------------------------------------------------------------------

CALIBRATE_IMAGE = IMAGE.but(required=True, section=None, help="the photograph (PNG/JPEG sRGB, or EXR linear)")
CALIBRATE_OVERLAY = Option("overlay", kind="path", flag="--output", aliases=("-o",), metavar="overlay.png",
                           type="Path | None", output=True, help="draw lines, horizon, layout")
SCENE_OUT = Option("scene_out", kind="path", metavar="DIR", type="Path | None", output=True,
                   help="write a SPEC scene folder (new, or an empty folder)")
FSPY_OUT = Option("fspy_out", kind="path", metavar="FILE.fspy", type="Path | None", output=True,
                  help="also write the calibration as an fSpy project (the photo inside, two vanishing points, the "
                       "principal point, the origin on the floor and a 1 m reference distance) to check and "
                       "correct in fSpy, then pass back with --camera")
#: ``sunlit calibrate`` in the command line's order.
CALIBRATE = (CALIBRATE_IMAGE, SHORT_MAX_SIZE, *PHOTO_ONLY_SCALE, CALIBRATE_OVERLAY,
             SCENE_OUT, FSPY_OUT)


class CalibrateRequest(_PhotoScale, options=(CALIBRATE_IMAGE, SHORT_MAX_SIZE, *PHOTO_ONLY_SCALE, CALIBRATE_OVERLAY,
                                             SCENE_OUT, FSPY_OUT)):
    """``sunlit calibrate``: camera, floor, horizon and layout of one photo."""


DECOMPOSE_IMAGE = SUN_IMAGE
DECOMPOSE_SCENE = SCENE.but(section=None, help="scene folder whose normal.exr gives the surfaces (else a layout is "
                                               "estimated)")
DECOMPOSE_METHOD = Option("method", choices=("sun_matte", "retinex"), default="sun_matte", type="str")
DECOMPOSE_OUTPUT = Option("output", kind="path", flag="--output", aliases=("-o",), required=True, metavar="DIR",
                          type="Path", output=True, help="folder to write (new, or empty)")
#: ``sunlit decompose`` in the command line's order.
DECOMPOSE = (DECOMPOSE_IMAGE, DECOMPOSE_SCENE, DECOMPOSE_METHOD, SHORT_MAX_SIZE,
             *PHOTO_ONLY_SCALE, DECOMPOSE_OUTPUT)


class DecomposeRequest(_PhotoScale, options=(DECOMPOSE_OUTPUT, DECOMPOSE_IMAGE, DECOMPOSE_SCENE, DECOMPOSE_METHOD,
                                             SHORT_MAX_SIZE, *PHOTO_ONLY_SCALE)):
    """``sunlit decompose``: albedo and shading of one photo into a scene folder."""

    def validate(self):
        if self.image is None and self.scene_dir is None:
            raise ParameterError("give the photo (IMAGE) or --scene DIR")
        for name, flag in (("camera_height", "--camera-height"), ("height_refs", "--height-refs")):
            if getattr(self, name) is not None:
                raise ParameterError(f"{flag} sets the scale of the depth, which decompose does not write (its "
                                     "layers have no scale); leave it out, or give it to calibrate or insert")
        super().validate()


# ---------------------------------------------------------------------------
# sunlit intrinsics, sunlit edit
# ---------------------------------------------------------------------------


def check_sun_irradiance(label, value) -> tuple:
    """E or R,G,B (text, a number or numbers), each > 0."""
    if isinstance(value, str):
        try:
            value = tuple(float(v) for v in value.split(","))
        except ValueError:
            value = ()
    elif not isinstance(value, (tuple, list)):
        value = (value,)
    if len(value) not in (1, 3):
        raise ParameterError(f"{label} must be E or R,G,B, got {value!r}")
    return tuple(check_number(label, v, 0, 1e9, lo_open=True) for v in value)


@dataclass(frozen=True)
class GrayCard:
    """``--gray-card``: the gray card photographed in the sun and in shadow (appendix Eqs. 21-22): each a
    box ``(x0, y0, x1, y1)`` of a registered photo's pixels (SPEC pixel edges: x0 <= x < x1), the card
    in shadow in ``shadow_view`` (by default the same photo). Its text (:meth:`__str__`) is the flag's."""

    sun_view: str
    sun_box: tuple
    shadow_view: str
    shadow_box: tuple

    def __str__(self) -> str:
        def box(b):
            return ",".join(number_text(v) for v in b)
        other = f"{self.shadow_view}:" if self.shadow_view != self.sun_view else ""
        return f"{self.sun_view}:{box(self.sun_box)}:{other}{box(self.shadow_box)}"


GRAY_CARD_FORM = "VIEW:X0,Y0,X1,Y1:X0,Y0,X1,Y1 (the card in the sun, then in shadow; VIEW2: before the second box " \
                 "when the card in shadow is in another photo)"


def check_gray_card(label, value) -> GrayCard:
    """``VIEW:X0,Y0,X1,Y1:[VIEW2:]X0,Y0,X1,Y1`` (text or a :class:`GrayCard`): two boxes of at least
    2 x 2 pixels, x0 < x1 and y0 < y1 within the largest photo, not overlapping in one photo."""
    if isinstance(value, dict) and set(value) == {f.name for f in dataclasses.fields(GrayCard)}:
        value = GrayCard(**value)                  # a run record's options
    if isinstance(value, GrayCard):
        value = str(value)
    parts = value.split(":") if isinstance(value, str) else []
    if len(parts) not in (3, 4) or not all(p.strip() for p in parts):
        raise ParameterError(f"{label} must be {GRAY_CARD_FORM}, got {value!r}")
    names = [parts[0].strip(), parts[2].strip() if len(parts) == 4 else parts[0].strip()]
    boxes = []
    for which, text in zip(("in the sun", "in shadow"), (parts[1], parts[-1])):
        b = check_numbers(f"{label} (the box {which})", text.split(","), 4, "X0,Y0,X1,Y1 (pixels)",
                          limit=MAX_SIZE_PX)
        if not (b[0] >= 0 and b[1] >= 0 and b[2] - b[0] >= 2 and b[3] - b[1] >= 2):
            raise ParameterError(f"{label}: the box {which} {text} must have 0 <= x0, 0 <= y0, x1 >= x0 + 2 and "
                                 "y1 >= y0 + 2 (pixels)")
        boxes.append(tuple(int(v) if float(v).is_integer() else v for v in b))
    (s, h) = boxes
    if names[0] == names[1] and s[0] < h[2] and h[0] < s[2] and s[1] < h[3] and h[1] < s[3]:
        raise ParameterError(f"{label}: the box in the sun {parts[1]} and the box in shadow {parts[-1]} overlap")
    return GrayCard(names[0], s, names[1], h)


def check_card_reflectance(label, value) -> tuple:
    """R or R,G,B (text, a number or numbers), each in (0, 1]."""
    rgb = check_sun_irradiance(label, value)
    if not all(v <= 1 for v in rgb):
        raise ParameterError(f"{label} must be a reflectance in (0, 1] (one number or R,G,B), got {list(rgb)}")
    return rgb


def check_sfm_threads(label, value) -> int:
    v = check_number(label, value, -1, MAX_THREADS, integer=True)
    if v == 0:
        raise ParameterError(f"{label} must be -1 (all cores) or at least 1, got {value}")
    return v


PHOTOS = Option("photos", kind="path", positional=True, required=True, type="Path",
                help="folder of 10-30 photos of the scene at one time of day")
ENVMAP = Option("envmap", kind="path", metavar="probe.exr", exclusive="environment", type="Path | None",
                help="the light probe: an equirectangular HDR map in the camera space of the reference view (SPEC "
                     "axes)")
SKY = Option("sky", choices=("perez",), exclusive="environment", type="str | None",
             help="no probe: a Perez sky fitted to the sky pixels of all the views (the appendix's suggested "
                  "extension), the distant ground below the horizon as the ground points' median colour")
INTRINSICS_SUN_DIR = Option("sun_dir", kind="numbers", count=3, what="X,Y,Z", metavar="X,Y,Z", exclusive="sun",
                            type="tuple | None", check=numbers(3, "X,Y,Z"),
                            help="the direction towards the sun in the reference view's camera space")
AUTO_SUN = Option("sun", choices=("auto",), exclusive="sun", type="str | None",
             help="auto: the sun whose shadows, cast by the proxy, best match the bright and dark points the "
                  "photos show")
SUN_IRRADIANCE = Option("sun_irradiance", metavar="E|R,G,B", type="tuple | None", check=check_sun_irradiance,
                        help="the sun's irradiance on a facing surface (the probe's units; one number or RGB), as a "
                             "gray card in the sun gives it; default: measured on the reconstructed ground in sun "
                             "and in shadow")
GRAY_CARD = Option("gray_card", metavar="VIEW:X0,Y0,X1,Y1:X0,Y0,X1,Y1", type="GrayCard | None",
                   check=check_gray_card,
                   help="a gray card photographed in the sun and in shadow, on reconstructed ground (appendix "
                        "Eqs. 21-22): its box in the sun, then in shadow, in one photo's pixels (VIEW2: before the "
                        "second box when that is in another photo); it gives the sun's irradiance and the colour "
                        "and scale of the sky and the distant ground, so the reflectance is in the card's units")
GRAY_CARD_REFLECTANCE = Option("gray_card_reflectance", metavar="R|R,G,B", type="tuple | None",
                               check=check_card_reflectance,
                               help="the gray card's reflectance (default 0.18: a photographer's gray card)")
WHITE_BALANCE = Option("white_balance", choices=("daylight", "none"), type="str | None",
                       help="without a gray card: daylight scales the layers' colour so that the light on the "
                            "sunlit ground is white, as a camera's daylight white balance makes a gray card in the "
                            "sun gray; none keeps the fitted sky's and the measured sun's colours (default: "
                            "daylight unless --gray-card or --sun-irradiance calibrates the light)")
VIEWS = Option("views", kind="names", metavar="A.png,B.png", type="tuple | None",
               check=lambda label, value: tuple(value),
               help="the photos to decompose (default: all registered)")
REFERENCE_VIEW = Option("reference_view", metavar="A.png", type="str | None",
                        help="the photo whose camera space --envmap and --sun-dir are in (default: the first by name)")
COLMAP = Option("colmap", kind="path", metavar="MODEL_DIR", type="Path | None",
                help="an existing COLMAP model of the photos (text or binary; a layers folder's sparse/0) instead of "
                     "running SfM; its images must be the photos (names and sizes)")
INTRINSICS_MAX_SIZE = Option("max_size", kind="int", default=1600, metavar="PX", type="int",
                             check=number(64, MAX_SIZE_PX, integer=True), help="feature extraction at most PX pixels")
SFM_THREADS = Option("sfm_threads", kind="int", default=1, metavar="N", type="int", check=check_sfm_threads,
                     help="COLMAP's threads (default 1: the same photos give the same model; -1: all cores, about "
                          "1.6x faster on two cores, but each run gives a slightly different model)")
RAYS = Option("rays", kind="int", default=64, metavar="N", type="int", check=number(4, 4096, integer=True),
              help="hemisphere rays per point (§5)")
VISIBILITY = Option("refine_visibility", flag="--visibility", choices={"proxy": False, "meanshift": True},
                    default=True, type="bool",
                    help="the points' sun visibility: the proxy's shadow rays, or those refined by §6's mean-shift "
                         "(docs/benchmarks.md measures both)")
LAYERS_OUTPUT = Option("output", kind="path", flag="--output", aliases=("-o",), required=True, metavar="DIR",
                       type="Path", output=True, help="the layers folder to write (new, or empty)")
#: ``sunlit intrinsics`` in the command line's order.
INTRINSICS = (PHOTOS, ENVMAP, SKY, INTRINSICS_SUN_DIR, AUTO_SUN, SUN_IRRADIANCE, GRAY_CARD, GRAY_CARD_REFLECTANCE,
              WHITE_BALANCE, VIEWS, REFERENCE_VIEW, COLMAP, INTRINSICS_MAX_SIZE, SFM_THREADS, RAYS, VISIBILITY,
              LAYERS_OUTPUT, NO_PROGRESS)
#: A gray card's reflectance when ``--gray-card-reflectance`` is not given (a photographer's 18% card).
GRAY_CARD_DEFAULT_REFLECTANCE = 0.18


class IntrinsicsRequest(OptionGroup, options=(
        PHOTOS, LAYERS_OUTPUT, ENVMAP, INTRINSICS_SUN_DIR, VIEWS, SUN_IRRADIANCE, COLMAP, REFERENCE_VIEW,
        INTRINSICS_MAX_SIZE, SFM_THREADS, RAYS, VISIBILITY, NO_PROGRESS, SKY, AUTO_SUN, GRAY_CARD,
        GRAY_CARD_REFLECTANCE, WHITE_BALANCE)):
    """``sunlit intrinsics`` (multi-view paper): ``envmap`` the probe (None: a Perez sky
    fitted to the photos' sky, ``sky="perez"``), ``sun_dir`` towards the sun in the
    reference view's camera space (None: from the views' shadows, ``sun="auto"``),
    ``sun_irradiance`` E or (R, G, B) on a surface facing the sun (None: estimated),
    ``gray_card`` the card in the sun and in shadow (:class:`GrayCard`; the appendix's calibration),
    ``white_balance`` without a card (:attr:`white_balance_mode`),
    ``refine_visibility`` §6 (False: the proxy's shadow rays, an ablation)."""

    def validate(self):
        if self.envmap is not None and self.sky is not None:
            raise ParameterError("give --envmap or --sky, not both")
        if self.sun_dir is not None and self.sun is not None:
            raise ParameterError("give --sun-dir or --sun, not both")
        if self.gray_card is not None and self.sun_irradiance is not None:
            raise ParameterError("give --gray-card or --sun-irradiance, not both (the card gives the sun's irradiance)")
        if self.gray_card is not None and self.white_balance is not None:
            raise ParameterError("give --gray-card or --white-balance, not both (the card sets the colour)")
        if self.gray_card_reflectance is not None and self.gray_card is None:
            raise ParameterError("--gray-card-reflectance needs --gray-card")

    @property
    def card_reflectance(self) -> tuple:
        """The gray card's reflectance, RGB."""
        r = self.gray_card_reflectance or (GRAY_CARD_DEFAULT_REFLECTANCE,)
        return tuple(r) * 3 if len(r) == 1 else tuple(r)

    @property
    def white_balance_mode(self) -> str:
        """"gray card", "daylight" (the default without a card or ``--sun-irradiance``) or "none"."""
        if self.gray_card is not None:
            return "gray card"
        if self.white_balance is not None:
            return self.white_balance
        return "none" if self.sun_irradiance is not None else "daylight"


EDIT_LAYERS = Option("layers", kind="path", positional=True, required=True, type="Path",
                     help="the layers folder written by `sunlit intrinsics -o`")
EDIT_VIEW = Option("view", required=True, metavar="A.jpg", type="str", help="the decomposed photo to edit")
RECOLOUR = Option("recolour", kind="path", metavar="MASK.png", type="Path | None",
                  help="the material: a mask the size of the view (white = the material, grey blends)")
def check_reflectance(label, value) -> tuple:
    """Three numbers in (0, 1] (a reflectance)."""
    rgb = check_numbers(label, value, 3, "R,G,B")
    if not all(0 < v <= 1 for v in rgb):
        raise ParameterError(f"{label} must be three numbers in (0, 1] (a reflectance), got {list(rgb)}")
    return rgb


def check_sunset(label, value) -> float:
    v = check_number(label, value)
    if not 0 <= v <= 1:
        raise ParameterError(f"{label} must be in [0, 1] (0: as photographed, 1: a low sun's colour), got {v}")
    return v


EDIT_ALBEDO = Option("albedo", kind="numbers", count=3, what="R,G,B", metavar="R,G,B", type="tuple | None",
                     check=check_reflectance, help="the material's new mean reflectance, linear, each in (0, 1]")
SUNSET = Option("sunset", kind="float", metavar="AMOUNT", type="float | None", check=check_sunset,
                help="0-1: how far the sun's colour moves towards that of a low sun (about 3000 K)")
EDIT_OUTPUT = Option("output", kind="path", flag="--output", aliases=("-o",), required=True, metavar="OUT.png",
                     type="Path", output=True, help="the edited view (PNG / JPEG: sRGB; EXR: linear)")
#: ``sunlit edit`` in the command line's order.
EDIT = (EDIT_LAYERS, EDIT_VIEW, RECOLOUR, EDIT_ALBEDO, SUNSET, EDIT_OUTPUT)


class EditRequest(OptionGroup, options=(EDIT_LAYERS, EDIT_VIEW, EDIT_OUTPUT, RECOLOUR, EDIT_ALBEDO, SUNSET)):
    """``sunlit edit``: one view of an intrinsics layers folder recoloured and / or its sun warmed."""


# ---------------------------------------------------------------------------
# sunlit lights
# ---------------------------------------------------------------------------


def check_panorama_width(label, value) -> int:
    v = check_number(label, value, 16, 16384, integer=True)
    if v % 2:
        raise ParameterError(f"{label} must be even (the panorama is 2:1), got {v}")
    return v


SOURCE = Option("source", kind="path", positional=True, required=True, type="Path",
                help="a scan folder, or an equirectangular HDR panorama")
LIGHTS_OUTPUT = Option("output", kind="path", flag="--output", aliases=("-o",), required=True, metavar="lights.json",
                       type="Path", output=True, help="the lights file")
LIGHTS_OVERLAY = Option("overlay", kind="path", metavar="lights.png", type="Path | None", output=True,
                        help="draw the panorama with each light's ellipse and rank (the file's order; yellow: the "
                             "directional light / sun)")
PANORAMA_OUT = Option("panorama_out", kind="path", metavar="pano.exr", type="Path | None", output=True,
                      help="write the panorama the lights were found on (scans: the relit mesh)")
RESPONSE = Option("response", metavar="GAMMA|FILE", type="str | None",
                  help="inverse camera response: a gamma (codes ** GAMMA) or a table file (one value per code, "
                       "columns per channel); default: the sRGB curve. Also lets an LDR panorama be used (its lights "
                       "are then lower bounds)")
MAX_LIGHTS = Option("max_lights", kind="int", default=16, metavar="N", type="int", check=number(1, 1000, integer=True),
                    help="report at most N lights")
PANORAMA_WIDTH = Option("panorama_width", kind="int", default=1024, metavar="PX", type="int",
                        check=check_panorama_width, help="width of a scan's panorama (height = width / 2)")
#: ``sunlit lights`` in the command line's order.
LIGHTS = (SOURCE, LIGHTS_OUTPUT, LIGHTS_OVERLAY, PANORAMA_OUT, RESPONSE, MAX_LIGHTS, PANORAMA_WIDTH, NO_PROGRESS)


class LightsRequest(OptionGroup, options=LIGHTS):
    """``sunlit lights``: the light sources of a scan folder or an HDR panorama, as a lights file."""


# ---------------------------------------------------------------------------
# sunlit demo, sunlit studio
# ---------------------------------------------------------------------------

DEMO_OUTPUT = Option("output", kind="path", flag="--output", aliases=("-o",), default="sunlit-demo", metavar="DIR",
                     type="Path", output=True,
                     help="folder for the scene, the composite and the comparison (new, or empty)")
DEMO_SIZE = Option("size", kind="int", default=320, type="int", check=number(32, 4096, integer=True),
                   help="image width in pixels (height 3/4 of it)")
DEMO_SAMPLES = Option("samples", kind="int", default=32, type="int", check=number(1, MAX_SAMPLES, integer=True),
                      help="path-tracing samples")
GROUND_TRUTH = Option("ground_truth", kind="bool", default=True, flag="--no-ground-truth", type="bool",
                      help="skip the ground-truth render")
#: ``sunlit demo`` in the command line's order.
DEMO = (DEMO_OUTPUT, DEMO_SIZE, DEMO_SAMPLES, GROUND_TRUTH)


class DemoRequest(OptionGroup, options=DEMO):
    """``sunlit demo``: the bundled example rendered, the bunny inserted."""


TARGET = Option("target", kind="path", positional=True, metavar="PHOTO|SCENE_DIR", type="Path | None",
                help="what to open first: a photo, a scene folder or an fSpy project (.fspy: its photo with "
                     "its camera; default: the bundled example courtyard)")
PORT = Option("port", kind="int", default=8765, type="int", check=number(1, 65535, integer=True), help="TCP port")
HOST = Option("host", default="127.0.0.1", type="str",
              help="address to bind; anything but a loopback address is reachable from the network (a warning "
                   "says so)")
ROOT = Option("root", kind="path", type="Path | None",
              help="the folder photos, scene folders and meshes are served from (default: PHOTO's folder, else the "
                   "current folder)")
STUDIO_OUT = Option("out", kind="path", type="Path | None",
                    help="where sessions, previews and renders go (default: ROOT/sunlit-studio)")
MAX_UPLOAD_MB = Option("max_upload_mb", kind="float", default=64, type="float", check=number(0.001, 1e5),
                       help="largest upload")
#: ``sunlit studio`` in the command line's order.
STUDIO = (TARGET, PORT, HOST, ROOT, STUDIO_OUT, MAX_UPLOAD_MB)


class StudioRequest(OptionGroup, options=STUDIO):
    """``sunlit studio``: serve the insertion workflow in the browser."""

    @property
    def max_upload(self) -> int:
        """The largest upload in bytes."""
        return int(self.max_upload_mb * 2**20)


__all__ = ["CALIBRATE", "DECOMPOSE", "DEMO", "EDIT", "GRAY_CARD_DEFAULT_REFLECTANCE", "INTRINSICS", "LIGHTS",
           "PHOTO_SECTION", "STUDIO", "SUN", "CalibrateRequest", "DecomposeRequest", "DemoRequest", "EditRequest",
           "GrayCard", "IntrinsicsRequest", "LightsRequest", "StudioRequest", "SunRequest"]
