"""``sunlit bench``'s options, each defined once, and the requests of
``bench make`` and ``bench run``. An ablation of ``bench run`` is an
insertion option (:mod:`sunlit.options.insert`): its methods are the
option's, its tag names the run's folder."""
from __future__ import annotations

from sunlit.errors import ParameterError
from sunlit.options import insert as ins
from sunlit.options.schema import Option, OptionGroup, number, same_value
from sunlit.validate import MAX_SAMPLES, MAX_SEED

KINDS = ("indoor", "outdoor", "outdoor-wild", "scan", "multiview", "real")
RUN_METHODS = ("projective", "outdoor", "envmap", "texture", "lights", "rich-intrinsics")

OUT = Option("out", kind="path", positional=True, required=True, type="Path", output=True,
             help="benchmark folder to create or extend")
CASES = Option("cases", kind="int", default=40, type="int", check=number(1, 100_000, integer=True),
               help="number of cases")
SEED = Option("seed", kind="int", default=0, type="int", check=number(0, MAX_SEED, integer=True),
              help="random seed (case i uses [seed, i]; a draw that fails the validity check is drawn again from "
                   "[seed, i, attempt])")
KIND = Option("kind", choices=KINDS, default="indoor", type="str",
              help="outdoor-wild: outdoor scenes under skies other than the Perez sky the outdoor method fits "
                   "(Hosek-Wilkie, single and multiple scattering), half partly cloudy, half seen through a camera "
                   "response other than sRGB (an 8-bit photo); scan: rooms filmed on a walk-through (mesh, "
                   "auto-exposed frames, poses, depth) with their true lights and exposures, for `sunlit lights` and "
                   "`bench run --method lights`; multiview: sunlit courtyards photographed from 12 views in an arc, "
                   "with each view's true reflectance, sun, sky and indirect layers, cameras and a light probe; "
                   "real: real photographs with hand-marked shadows, horizons and focal lengths (--photos), "
                   "copied and checked, for `bench run` (docs/SPEC.md, \"A real-photo benchmark\")")
RES = Option("res", kind="int", type="int | None", check=number(32, 8192, integer=True),
             help="image width (height is 3/4 of it); default 512, scans 320")
MAKE_SAMPLES = Option("samples", kind="int", type="int | None", check=number(1, MAX_SAMPLES, integer=True),
                      help="path-tracing samples (denoised); default 32, scans 16")
FRAMES = Option("frames", kind="int", default=40, type="int", check=number(1, 10_000, integer=True),
                help="scans: frames on the walk-through (plus up to 3 looking at the sun through the window)")
VIEWS = Option("views", kind="int", default=12, type="int", check=number(2, 100, integer=True),
               help="multiview: photos per case, in an arc of 50-80 deg")
MESHES = Option("meshes", kind="path", metavar="DIR", type="Path | None",
                help="extra meshes to insert (OBJ/PLY/STL/glTF)")
PROBE_SUN = Option("probe_sun", kind="bool", default=False, type="bool",
                   help="indoor and outdoor: each envmap.exr shows the sun's disk (0.53 deg, the case's sun "
                        "irradiance) as a light probe shot in sunlight does; gt/envmap_without_sun.exr keeps the "
                        "render without it")
PROFILES = ("dev", "wide", "foliage", "cluttered", "receivers")
_WIDE = ("rooms 2-12 m, 0-3 windows 0.5-2.4 m high with sills at 0-1.2 m, skylights, plain or textured walls, tiled, "
         "wooden or carpet floors, furniture and clutter off the room's axes, field of view 35-100 deg, tilted and "
         "rolled cameras; outdoors streets and courtyards, trees, partly cloudy skies")
PROFILE = Option("profile", choices=PROFILES, default="dev", type="str", help=(
    f"dev: the development set's ranges (every estimator is tuned on them); wide (indoor and outdoor kinds): a test "
    f"profile drawn outside them ({_WIDE}). Make the wide set once with --seed 90210 and use it only to measure a "
    f"finished change; foliage (multiview kind): casters the reconstruction's proxy lacks - two trees of "
    f"leaf-alpha cards, poles with wires, a building behind the cameras in no view - on gravel, grass or paving "
    f"before brick facades, the sun behind the cameras (docs/SPEC.md, \"A multi-view benchmark case\"); cluttered "
    f"(indoor kind): the dev rooms and objects as drawn, their walls textured and 6-10 textured boxes standing "
    f"behind the object (what glass and metal see in a lived-in room); receivers (indoor kind): dev rooms with a "
    f"low sun and a wall section or step across the object's shadow, which falls partly on it"))
PHOTOS = Option("photos", kind="path", metavar="DIR", type="Path | None",
                help="real: the folder of photos and their annotations (annotations.json, or one "
                     "annotations-GROUP.json per annotator); default the repository's experiments/data/real_photos")
#: ``sunlit bench make`` in the command line's order.
BENCH_MAKE = (OUT, CASES, SEED, KIND, PROFILE, RES, MAKE_SAMPLES, FRAMES, VIEWS, MESHES, PROBE_SUN, PHOTOS)


class BenchMakeRequest(OptionGroup, options=BENCH_MAKE):
    """``sunlit bench make``: ``cases`` benchmark cases of ``kind`` in ``out``; ``res`` and
    ``samples`` None: the kind's (512 px and 32 samples, scans 320 px and 16)."""

    def validate(self):
        if self.profile == "wide" and self.kind not in ("indoor", "outdoor", "outdoor-wild"):
            raise ParameterError(f"--profile wide: only indoor, outdoor and outdoor-wild cases have a wide profile, "
                                 f"not --kind {self.kind}")
        if self.profile == "receivers" and self.kind != "indoor":
            raise ParameterError(f"--profile receivers: only indoor cases have a receivers profile, "
                                 f"not --kind {self.kind}")
        if self.profile == "foliage" and self.kind != "multiview":
            raise ParameterError(f"--profile foliage: only multiview cases have a foliage profile, "
                                 f"not --kind {self.kind}")
        if self.profile == "cluttered" and self.kind != "indoor":
            raise ParameterError(f"--profile cluttered: only indoor cases have a cluttered profile, "
                                 f"not --kind {self.kind}")
        if self.views != VIEWS.default and self.kind != "multiview":
            raise ParameterError(f"--views: only multiview cases have views, not --kind {self.kind}")
        scan = self.kind == "scan"
        self.res = self.res if self.res is not None else (320 if scan else 512)
        self.samples = self.samples if self.samples is not None else (16 if scan else 32)
        self.res = number(32, 4096 if scan else 8192, integer=True)("--res", self.res)
        self.samples = number(1, MAX_SAMPLES, integer=True)("--samples", self.samples)
        if scan:
            self.frames = number(4, 10_000, integer=True)("--frames", self.frames)


DIR = Option("dir", kind="path", positional=True, required=True, type="Path",
             help="benchmark folder made by `sunlit bench make`")
METHOD = Option("method", choices=RUN_METHODS, default="projective", type="str",
                help="lights: `sunlit lights` on scan cases (bench make --kind scan), scored for detection, sun "
                     "direction, positions, intensities and exposures (--mode and --samples unused); rich-intrinsics: "
                     "`sunlit intrinsics` on multiview cases (bench make --kind multiview), its layers scored against "
                     "the true ones beside the single view's (results/rich-intrinsics[-noprobe]/; --mode and "
                     "--samples unused)")
MODE = Option("mode", choices=("given", "intrinsics", "geometry", "image"), default="given", type="str")
RUN_SAMPLES = Option("samples", kind="int", default=32, type="int", check=number(1, MAX_SAMPLES, integer=True),
                     help="path-tracing samples per insertion")
LIMIT = Option("limit", kind="int", type="int | None", check=number(1, 1_000_000, integer=True),
               help="score only the first N cases")
JOBS = Option("jobs", kind="int", default=1, type="int", check=number(1, 256, integer=True),
              help="cases in parallel processes, the cores split between them (each render already uses every core)")
RUN_KIND = Option("kind", choices=("cases", "real"), type="str | None",
                  help="real: score `sunlit sun` on a real-photo benchmark (bench make --kind real): the shadow "
                       "direction against the hand-marked shadows, the focal, the horizon, the confidence's "
                       "reliability (--method, --mode and --samples unused); default: the folder's own kind")
RENDER = Option("render", kind="bool", default=True, flag="--no-render", type="bool",
                help="real: only the sun's scores, no insertion (by default the bunny is inserted at each photo's "
                     "ground point with --samples samples, at 512 px, for the contact sheet)")
PROBE = Option("probe", kind="bool", default=True, flag="--no-probe", type="bool",
               help="rich-intrinsics: without the case's light probe and sun direction (--sky perez --sun auto: the "
                    "sun from the views' shadows, a Perez sky fitted to the views), the sun's irradiance still given")
FRESH = Option("fresh", kind="bool", default=False, type="bool",
               help="re-render every case (by default results of an earlier run with the same samples are reused)")

# ablations: insertion options with a benchmark's help, and the benchmark's own
ABLATION = "ablation"
ORACLE_SCALE = Option("oracle_scale", kind="bool", default=False, group=ABLATION, type="bool", methods=ins.METHODS,
                      help="diagnostic, image mode: give the true camera height (from the case's depth) as "
                           "--camera-height, to separate the metric-scale error (oraclescale)")
#: The ``--oracle-*`` diagnostics (issue 32 item 5): each replaces one part intrinsics (or geometry,
#: image) mode estimates by the case's truth, so that a run with it separates that part's loss.
ORACLE_SUN = Option("oracle_sun", kind="bool", default=False, group=ABLATION, type="bool", methods=("projective",),
                    help="diagnostic: give the case's true sun direction as --sun-dir (the sun estimate, and the "
                         "window out of view it finds for the envmap, are then not run) (oraclesun)")
ORACLE_ENVMAP = Option("oracle_envmap", kind="bool", default=False, group=ABLATION, type="bool",
                       methods=("projective",),
                       help="diagnostic: give the case's envmap.exr, the true shape of the environment light (its "
                            "scale still calibrated to the photo, as any given envmap) (oracleenv)")
ORACLE_STRENGTHS = ("none", "env", "sun", "both")
ORACLE_STRENGTH = Option("oracle_strength", choices=ORACLE_STRENGTHS, default="none", group=ABLATION, type="str",
                         methods=("projective",),
                         help="diagnostic: give the true strength of the environment (env: shading_env.exr, the "
                              "envmap scaled to it near the object), of the sun (sun: shading_sun.exr, the sunlight "
                              "map's direct shading), or both (tag strengthVALUE)")
USER_HEIGHT_REFS = Option("user_height_refs", kind="bool", default=False, group=ABLATION, type="bool",
                          methods=("outdoor", "projective"),
                          help="image mode: give --height-refs as a user would click them (heightrefs): up to two "
                               "vertical edges of the room (walls, furniture) from the floor to 0.5-2.2 m, their "
                               "heights to the centimetre")
USER_SUN_LINES = Option("user_sun_lines", kind="bool", default=False, group=ABLATION, type="bool",
                        methods=("outdoor", "projective"),
                        help="give --sun-lines as a user would draw them, clicked to the pixel (sunlines): outdoor "
                             "method, a 1.5 m pole at the insertion point and its shadow; projective, two points in "
                             "the sun on occluders and their shadows' points on the floor (image mode: occluders on "
                             "the walls, which the layout has depth for)")


def _ablation(o: Option, help: str) -> Option:
    return o.but(group=ABLATION, help=help, methods=o.methods or ins.METHODS)


#: The ablations in the command line's order.
ABLATIONS = (
    _ablation(ins.SHADOW_REFINE, "shadow refinement step 1 (tag shadowVALUE)"),
    _ablation(ins.CALIBRATE_ENVMAP, "given envmaps used as they are (nocalib)"),
    _ablation(ins.UNSEEN_FILL, "projective, envmap estimated: the unseen directions' fill (tag unseenVALUE)"),
    _ablation(ins.NEAR_FIELD, "what reflections and refractions see (tag nearVALUE)"),
    _ablation(ins.SHADOW_RECEIVERS, "projective: what receives the object's shadow (tag receiversVALUE)"),
    _ablation(ins.DECOMPOSITION, "geometry/image modes: the intrinsic decomposition (tag VALUE)"),
    ORACLE_SCALE, ORACLE_SUN, ORACLE_ENVMAP, ORACLE_STRENGTH, USER_HEIGHT_REFS, USER_SUN_LINES,
    _ablation(ins.SKY_SUN, "outdoor method: the automatic sun from the shadows alone (noskysun)"),
    _ablation(ins.PLANE_PHOTO, "outdoor method: reflections and refractions see the photo's ground (planephoto)"),
    _ablation(ins.SHADOWS, "outdoor method: real shadows on the object (tag texture)"),
    _ablation(ins.FULL_FRAME, "path-trace every pixel (fullframe)"),
    _ablation(ins.ADAPTIVE_THRESHOLD, "Cycles adaptive sampling threshold (adaptiveT)"),
)
#: Each ablation's tag in the run's folder name METHOD-MODE-TAG, in the tags' order.
TAGS = {"shadow_refine": lambda v: f"shadow{v}", "calibrate_envmap": lambda v: "nocalib",
        "unseen_fill": lambda v: f"unseen{v}", "near_field": lambda v: f"near{v}",
        "shadow_receivers": lambda v: f"receivers{v}",
        "oracle_scale": lambda v: "oraclescale", "oracle_sun": lambda v: "oraclesun",
        "oracle_envmap": lambda v: "oracleenv", "oracle_strength": lambda v: f"strength{v}",
        "decomposition": lambda v: v, "sky_sun": lambda v: "noskysun",
        "plane_reflects_photo": lambda v: "planephoto", "user_sun_lines": lambda v: "sunlines",
        "user_height_refs": lambda v: "heightrefs", "shadows": lambda v: v, "full_frame": lambda v: "fullframe",
        "adaptive_threshold": lambda v: f"adaptive{v:g}"}
#: ``sunlit bench run`` in the command line's order.
BENCH_RUN = (DIR, METHOD, MODE, RUN_KIND, RUN_SAMPLES, LIMIT, JOBS, FRESH, RENDER, PROBE, *ABLATIONS)
SECTIONS = {ABLATION: "ablations (each writes METHOD-MODE-TAG)"}


class BenchRunRequest(OptionGroup, options=BENCH_RUN):
    """``sunlit bench run``: score ``method`` in ``mode`` on the cases of ``dir``;
    the ablations (:attr:`options`, :attr:`tag`) change one insertion option each."""

    def validate(self):
        if not self.probe and self.method != "rich-intrinsics":
            raise ParameterError(f"--no-probe: only --method rich-intrinsics takes it, not --method {self.method}")
        for o in ABLATIONS:
            v = getattr(self, o.name)
            if same_value(v, o.default):
                continue
            if not o.applies_to(self.method):
                raise ParameterError(ins.ignored(o, self.method))

    @property
    def options(self) -> dict:
        """The insertion options the ablations set (by field name)."""
        return {o.name: getattr(self, o.name) for o in ABLATIONS if not same_value(getattr(self, o.name), o.default)}

    @property
    def tag(self) -> str | None:
        """The run's tag (its folder METHOD-MODE-TAG), None without an ablation."""
        opts = self.options
        return "-".join(TAGS[k](opts[k]) for k in TAGS if k in opts) or None


__all__ = ["ABLATIONS", "BENCH_MAKE", "BENCH_RUN", "SECTIONS", "BenchMakeRequest", "BenchRunRequest"]
