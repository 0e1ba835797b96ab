"""The ``sunlit`` command line: parse, call the library, report.

Every subcommand has ``--help``. Flags come in argument groups that are the
library's option groups (:mod:`sunlit.options`), defined once and shared by
``insert`` and ``animate``; flag text is parsed here (numbers, pixels,
lines) and every value is checked once, by the option groups. User mistakes
(bad files, bad flags, missing optional dependencies, unwritable outputs)
are printed as one line ``sunlit: error: ...`` with exit status 2; nothing
half-written is left behind. Library warnings are printed as one line
``sunlit: warning: ...``. Ctrl-C exits with status 130 and SIGTERM with 143,
removing temporary files.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import sys
import warnings
from pathlib import Path

from sunlit import __version__
from sunlit.errors import ParameterError, SunlitError, SunlitWarning
from sunlit.options import (
    NEAR_FIELDS,
    AnimateRequest,
    EstimationOptions,
    InsertRequest,
    OutdoorOptions,
    PhotoOptions,
    PlacementOptions,
    RenderOptions,
)
from sunlit.validate import MAX_SAMPLES, MAX_SEED, MAX_SIZE_PX, check_number, check_numbers


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``sunlit: error: ...``, exit 2), and
    negative comma-separated values (``--at -1,5``, ``--sun-dir -0.3,-1,0``)
    read as values, not as options."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-\.?\d[\d.eE+-]*(,[-+]?\.?\d[\d.eE+-]*)*$")

    def error(self, message):
        self.exit(2, f"sunlit: error: {self.prog}: {message} (see {self.prog} --help)\n")


# ---------------------------------------------------------------------------
# Parsing flag text (values are checked by the option groups)
# ---------------------------------------------------------------------------


def numbers(n: int, what: str):
    """argparse type: ``n`` comma-separated numbers."""
    def parse(text):
        try:
            vals = tuple(float(x) for x in text.replace(" ", "").split(","))
        except ValueError:
            vals = ()
        if len(vals) != n:
            raise argparse.ArgumentTypeError(f"must be {what} ({n} comma-separated numbers), got {text!r}")
        return vals
    return parse


def parse_lines(text, flag: str, count: int | None = None) -> tuple:
    """``x1,y1,x2,y2;x3,y3,x4,y4;...`` -> a tuple of (2, 2) arrays."""
    import numpy as np

    from sunlit.validate import check_lines
    try:
        parts = [[float(v) for v in p.split(",")] for p in str(text).strip().strip(";").split(";")]
    except ValueError:
        parts = []
    if not parts or any(len(p) != 4 for p in parts):
        parts = []                                  # check_lines gives the message
    return check_lines(f"{flag} {text!r}", [np.asarray(p) for p in parts], count)


def parse_height_refs(text) -> tuple | None:
    """``fx,fy,tx,ty,m;...`` -> a tuple of 5-tuples (checked by PhotoOptions), or None."""
    if text is None:
        return None
    parts = []
    for p in str(text).strip().strip(";").split(";"):
        try:
            parts.append(tuple(float(v) for v in p.split(",")))
        except ValueError:
            raise ParameterError(f"--height-refs {text!r}: give FOOT_X,FOOT_Y,TOP_X,TOP_Y,METRES per "
                                 "reference, separated by ';'") from None
    return tuple(parts)


# ---------------------------------------------------------------------------
# Argument groups = option groups
# ---------------------------------------------------------------------------


def _add_inputs(p, scene_required=False):
    g = p.add_argument_group("inputs")
    g.add_argument("image", nargs="?", type=Path,
                   help="the photograph (PNG/JPEG sRGB, or EXR linear); default: the scene folder's image")
    g.add_argument("--scene", type=Path, metavar="DIR", required=scene_required,
                   help="scene folder (SPEC layout)")
    g.add_argument("--max-size", type=int, metavar="PX",
                   help="work at a long side of at most PX pixels (large JPEGs are decoded reduced: "
                        "bounds time and memory)")


def _add_object(p, animate=False):
    g = p.add_argument_group("object")
    g.add_argument("--object", "--mesh", dest="mesh", type=Path, required=True,
                   help="mesh file: OBJ, PLY, STL, glTF or GLB")
    if not animate:
        g.add_argument("--at", type=numbers(2, "COL,ROW"), required=True, metavar="COL,ROW",
                       help="pixel of the photo where the object stands (fractional values allowed: "
                            "integers are pixel centres)")
    g.add_argument("--height", type=float, required=True, help="object height in scene units (metres)")
    g.add_argument("--up", choices=["y", "z"], default="y", help="the mesh's up axis")
    if not animate:
        g.add_argument("--rotate", type=float, default=0.0, metavar="DEG",
                       help="turn about the up axis, counter-clockwise seen from above")
    g.add_argument("--albedo", type=numbers(3, "R,G,B"), metavar="R,G,B",
                   help="override the mesh's materials: linear base colour")
    g.add_argument("--roughness", type=float, help="override: Principled roughness [0,1]")
    g.add_argument("--metallic", type=float, help="override: metallic [0,1]")
    g.add_argument("--transmission", type=float, help="override: transmission [0,1] (glass)")


def _add_render(p, samples: int, compositing=True):
    g = p.add_argument_group("rendering")
    g.add_argument("--samples", type=int, default=samples, help="path-tracing samples per pixel")
    g.add_argument("--seed", type=int, default=0, help="render seed")
    g.add_argument("--no-denoise", action="store_true", help="turn OpenImageDenoise off")
    g.add_argument("--denoise-quality", choices=["high", "fast"], default="high",
                   help="OpenImageDenoise quality: fast (its fast prefilter and mode) saves ~0.5 s at 512 px, "
                        "for previews")
    g.add_argument("--full-frame", action="store_true",
                   help="path-trace every pixel (by default only the region the object, its shadow and the "
                        "light it bounces can change; the rest of the composite is the photo)")
    g.add_argument("--adaptive-threshold", type=float, default=0.0, metavar="T",
                   help="Cycles adaptive sampling: a pixel stops once its noise is below T (0: off)")
    g.add_argument("--device", choices=["auto", "cpu", "gpu"], default="auto",
                   help="where Cycles runs: auto takes a GPU (OptiX, CUDA, HIP) when one is found, else the CPU")
    if compositing:
        g.add_argument("--composite", choices=["ratio", "additive"], default="ratio",
                       help="ratio: photo x (plane with / without object), one render with Cycles' "
                            "shadow catcher (outdoor paper Eq. 18-19); additive: Debevec's "
                            "photo + (with - without), two renders")
        g.add_argument("--near-field", choices=list(NEAR_FIELDS), default="room",
                       help="what reflections and refractions in the object see besides the envmap and the "
                            "lit plane: plane = also the photo on the plane beyond the patch the sunlight map "
                            "lights; mesh = also the visible scene meshed from the depth map, textured with "
                            "the photo; room = also a box fitted to the room around that mesh, its walls "
                            "showing the envmap with the room's parallax (indoor method; outdoors room "
                            "means plane, which measured best there)")


def _add_estimation(p, projective=True):
    g = p.add_argument_group("estimation")
    g.add_argument("--sun-dir", type=numbers(3, "X,Y,Z"), metavar="X,Y,Z",
                   help="sun direction in camera space (towards the sun); overrides lighting.json")
    if projective:
        g.add_argument("--shadow-refine", choices=["auto", "global", "none"], default="auto",
                       help="shadow refinement step 1: match the virtual shadow's darkness to the real "
                            "shadows nearby (auto: only when the envmap is estimated)")
        g.add_argument("--no-envmap-calibration", action="store_true",
                       help="use a given envmap as it is (by default it is scaled so its shading on the "
                            "plane equals the photo's environment shading next to the object)")
        g.add_argument("--sun-side", choices=["left", "right"],
                       help="when the estimate is uncertain: its best hypothesis (the estimate or a rival) "
                            "with the sun on this side of the view")
        g.add_argument("--unseen-fill", choices=["room", "mean"], default="room",
                       help="without envmap.exr: the directions the photo does not show take the room "
                            "completed as a box (with the window the sun came through, when out of view) "
                            "or the mean of those it shows")
        g.add_argument("--lights", type=Path, metavar="lights.json",
                       help="a lights file from `sunlit lights`: its point lights (position, colour, power) "
                            "join the render, their pixels are taken out of the envmap so they do not count "
                            "twice, and its sun direction is used when none is given. A scan's file is in "
                            "the scan's world frame: the scene's camera.json then needs world_to_camera")
        g.add_argument("--lights-exposure", type=float, metavar="T",
                       help="the photo's exposure in the lights file's units (default: the file's exposure "
                            "of the frame with the photo's file name, else 1)")
        g.add_argument("--diffusion-model", type=Path, metavar="DIR",
                       help="shadow refinement step 2: a local diffusers inpainting model folder "
                            "(needs diffusers + torch; nothing is downloaded)")


def _add_photo_only(p, models=True):
    g = p.add_argument_group("photo-only estimation (what the scene folder lacks)")
    g.add_argument("--fov", type=float, metavar="DEG",
                   help="horizontal field of view, when camera.json is absent (otherwise from "
                        "vanishing points)")
    g.add_argument("--K", type=numbers(4, "FX,FY,CX,CY"), metavar="FX,FY,CX,CY",
                   help="intrinsics in pixels of the photo, when camera.json is absent")
    g.add_argument("--camera-height", type=float, metavar="M",
                   help="photo-only scale: the camera's height above the floor in scene units (default: "
                        "estimated - eye level 1.6 m, the ceiling when the layout sees it, --height-refs)")
    g.add_argument("--height-refs", metavar="FX,FY,TX,TY,M[;...]",
                   help="photo-only scale from vertical edges of known height, in photo pixels: each the "
                        "foot where the edge meets the floor, its top straight above, and its height in "
                        "metres (a door 2.0, a table 0.75); several are combined, the record has each")
    if not models:
        return
    g.add_argument("--plane-normal", type=numbers(3, "X,Y,Z"), metavar="X,Y,Z",
                   help="normal of the surface at --at (camera space), instead of normal.exr or the "
                        "estimated layout (e.g. a table top)")
    g.add_argument("--depth-model", type=Path, metavar="FILE",
                   help="optional learned depth (and normal) estimator: a local TorchScript file "
                        "(see sunlit.adapters) instead of the classical layout")
    g.add_argument("--intrinsics-model", type=Path, metavar="FILE",
                   help="optional learned albedo/shading estimator: a local TorchScript file "
                        "instead of the classical decomposition")
    g.add_argument("--decomposition", choices=["sun_matte", "retinex"], default="sun_matte",
                   help="photo-only intrinsic layers when shading.exr is absent: sun matte "
                        "(sun patches matted, sun/shadow ratio measured) or plain Retinex")
    g.add_argument("--layout", choices=["box", "ground"],
                   help="photo-only geometry: a room box or the ground plane alone (default: box "
                        "for projective, ground for outdoor)")
    g.add_argument("--wall-lines", metavar="X1,Y1,X2,Y2[;...]",
                   help="photo-only ground layout: lines on the ground (photo pixels) where vertical "
                        "planes - walls, fences, facades - stand on it (§2.2's coarse geometry)")


def _add_outdoor(p):
    g = p.add_argument_group("outdoor method (--method outdoor)")
    g.add_argument("--sun-lines", metavar="X1,Y1,X2,Y2;X3,Y3,X4,Y4",
                   help="the sun from lines in photo pixels. --method outdoor: two lines, a vertical object "
                        "from its base to its top and its shadow on the ground from the same base to the "
                        "shadow's tip. projective: one or more lines, each from a point on an occluder (a "
                        "window corner, a table corner) to the point where its shadow falls, both on surfaces "
                        "the depth map has (the directions are averaged; their spread is recorded)")
    g.add_argument("--sun-scribbles", type=Path, metavar="IMAGE",
                   help="image the photo's size, non-black where the ground is sunlit (with "
                        "--shadow-scribbles: the shadow matte by closed-form matting)")
    g.add_argument("--shadow-scribbles", type=Path, metavar="IMAGE",
                   help="image the photo's size, non-black where the ground is in shadow")
    g.add_argument("--material-strokes", type=Path, metavar="IMAGE",
                   help="image the photo's size on black, one colour per material, each stroke over "
                        "lit and shadowed pixels of that material (default: materials grouped "
                        "automatically from the albedo)")
    g.add_argument("--shadows", choices=["sunlight_map", "texture"], default="sunlight_map",
                   help="real shadows on the object: sunlight_map (the ground matte projected by a "
                        "light; right for glossy and glass objects) or texture (Eq. 17, the matte "
                        "mapped onto the surface; two renders)")
    g.add_argument("--min-inv-rho", type=float, metavar="K",
                   help="bound 1/albedo >= K in the illumination solve (default 1 when sky is "
                        "visible, else the paper's 5)")
    g.add_argument("--plane-photo", action="store_true",
                   help="reflections and refractions in the object see the photo's ground instead of the "
                        "proxy plane lit by the estimate (better for metal and glass, slightly worse "
                        "for diffuse and glossy objects on the benchmark)")
    g.add_argument("--no-sky-sun", action="store_true",
                   help="automatic sun from the shadows alone (by default the visible sky's Perez fit "
                        "weighs in, Lalonde et al.)")
    g.add_argument("--specular", action="store_true",
                   help="glossy ground (wet asphalt, polished stone): after the diffuse solve, alternate "
                        "the material (Eq. 15) and illumination (Eq. 16) updates on the strokes' box")
    g.add_argument("--specular-exponent", type=float, metavar="ALPHA",
                   help="the constant Phong exponent of --specular (default 20)")


def _material(args):
    if all(getattr(args, k) is None for k in ("albedo", "roughness", "metallic", "transmission")):
        return None
    from sunlit.scene import Material
    kw = {"base_color": args.albedo} if args.albedo is not None else {}
    kw.update({k: getattr(args, k) for k in ("roughness", "metallic", "transmission") if getattr(args, k) is not None})
    for k, v in kw.items():
        if k != "base_color":
            check_number(f"--{k}", v, 0, 1)
    return Material(**kw)


def _options(args) -> dict:
    """The option groups from the parsed flags (absent flags: the defaults)."""
    a = vars(args)
    lines = a.get("wall_lines")
    sun_lines = a.get("sun_lines")
    indoor = a.get("method", "outdoor") == "projective"        # occluder -> shadow pairs, any number
    sun_lines = None if sun_lines is None else parse_lines(sun_lines, "--sun-lines", None if indoor else 2)
    return {
        "render": RenderOptions(samples=args.samples, seed=args.seed, denoise=not args.no_denoise,
                                progress=True, composite=a.get("composite", "ratio"),
                                near_field=a.get("near_field", "room"), full_frame=args.full_frame,
                                adaptive_threshold=args.adaptive_threshold, device=args.device,
                                denoise_quality=a.get("denoise_quality", "high")),
        "estimation": EstimationOptions(sun_dir=args.sun_dir, sun_lines=sun_lines if indoor else None,
                                        shadow_refine=a.get("shadow_refine", "auto"),
                                        calibrate_envmap=not a.get("no_envmap_calibration", False),
                                        unseen_fill=a.get("unseen_fill", "room"), sun_side=a.get("sun_side"),
                                        diffusion_model=a.get("diffusion_model"), lights=a.get("lights"),
                                        lights_exposure=a.get("lights_exposure")),
        "photo": PhotoOptions(camera_height=args.camera_height, height_refs=parse_height_refs(a.get("height_refs")),
                              fov_deg=args.fov, K=args.K,
                              plane_normal=a.get("plane_normal"), decomposition=a.get("decomposition", "sun_matte"),
                              depth_model=a.get("depth_model"), intrinsics_model=a.get("intrinsics_model"),
                              layout=a.get("layout"),
                              wall_lines=None if lines is None else parse_lines(lines, "--wall-lines")),
        "outdoor": OutdoorOptions(sun_lines=None if indoor else sun_lines,
                                  sun_scribbles=args.sun_scribbles, shadow_scribbles=args.shadow_scribbles,
                                  material_strokes=args.material_strokes, shadows=args.shadows,
                                  min_inv_rho=args.min_inv_rho, sky_sun=not args.no_sky_sun,
                                  plane_reflects_photo=args.plane_photo, specular=args.specular,
                                  specular_exponent=args.specular_exponent)}


# ---------------------------------------------------------------------------
# Commands
# ---------------------------------------------------------------------------


def _add_insert(sub):
    p = sub.add_parser(
        "insert", help="insert a 3D object into a photo with consistent sun and shadows",
        description="Insert a mesh into a photograph. The object stands on the surface seen at "
                    "--at (the proxy plane), is lit by the environment map and the sunlight map "
                    "(real shadows fall on it) and casts its shadow into the photo through the "
                    "shadow-catcher ratio (no double shadows). Maps come from --scene DIR "
                    "(camera.json, depth.exr, normal.exr, shading.exr and optionally albedo.exr, "
                    "shading_sun.exr, envmap.exr, lighting.json). Whatever is missing is estimated "
                    "from the photo: the camera from vanishing points (`sunlit calibrate`; "
                    "--fov/--K override), depth and normals from a box layout with the floor "
                    "--camera-height below the camera, albedo and shading by the sun-matte "
                    "decomposition (`sunlit decompose`), the sun direction from the shadows "
                    "(`sunlit sun`), the envmap by reprojecting the photo. A bare photo works: "
                    "sunlit insert photo.jpg --object bunny.ply --at X,Y --height 0.3 -o out.png",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    _add_inputs(p)
    p.add_argument("--method", choices=["projective", "outdoor"], default="projective",
                   help="projective: indoor projective-shading sunlight map; outdoor: legacy outdoor "
                        "photo (sun + Perez sky + surroundings solved from the photo, ground shadow "
                        "matte cast onto the object, no double shadows)")
    _add_object(p)
    _add_render(p, samples=64)
    _add_estimation(p)
    _add_photo_only(p)
    _add_outdoor(p)
    p.add_argument("-o", "--output", type=Path, required=True,
                   help="OUT.png | OUT.exr; also writes OUT.mask.png and OUT.json")
    p.add_argument("--save-envmap", action="store_true",
                   help="also write OUT.envmap.exr, the environment map the object was lit with (camera space, "
                        "SPEC axes, after calibration; --method outdoor always writes it)")
    p.add_argument("--blend", type=Path, metavar="FILE.blend",
                   help="also save the assembled Cycles scene (camera and photo, shadow-catcher plane, sunlight "
                        "map, envmap world, object, render settings and a compositor giving the composite, "
                        "images packed) as a .blend for Blender 5; rendering it there (F12) gives the composite")
    p.set_defaults(func=cmd_insert)


def insert_request(args) -> InsertRequest:
    placement = PlacementOptions(mesh=args.mesh, at=args.at, height=args.height, up_axis=args.up,
                                 rotate_deg=args.rotate, material=_material(args))
    return InsertRequest(placement, output=args.output, image=args.image, scene_dir=args.scene,
                         max_size=args.max_size, blend=getattr(args, "blend", None),
                         save_envmap=getattr(args, "save_envmap", False), **_options(args))


def cmd_insert(args):
    from sunlit.pipelines import outdoor, projective
    record = (outdoor if args.method == "outdoor" else projective).insert(insert_request(args))
    t = record["timings"]
    _say(f"wrote {args.output} (+ .mask.png, .json) in {sum(t.values()):.1f} s "
         f"(render {t.get('render', 0):.1f} s)")
    return 0


def _add_animate(sub):
    p = sub.add_parser(
        "animate", help="move an object through an outdoor photo along a ground path (video or frames)",
        description="Animate a mesh through a photograph (outdoor paper §4): the outdoor method "
                    "estimates the sun, sky, surroundings and the ground's shadow matte once, then "
                    "every frame places the object on the ground along the keyframed path and "
                    "renders it with the same light - real shadows fall on it as it moves through "
                    "them, its own shadow only darkens sunlit ground. Frames render in parallel "
                    "processes. Path file: {\"fps\": 24, \"keyframes\": [{\"frame\": 0, \"at\": "
                    "[COL, ROW]}, {\"frame\": 47, \"at\": [COL, ROW], \"rotate\": 90, \"lift\": 0.2}]} "
                    "(pixels of the photo; positions interpolated on the ground plane; lift in scene "
                    "units above the ground; at most 10000 frames).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    _add_inputs(p)
    p.add_argument("--path", type=Path, required=True, metavar="keyframes.json", help="the keyframed path")
    _add_object(p, animate=True)
    _add_render(p, samples=32, compositing=False)
    _add_estimation(p, projective=False)
    _add_photo_only(p)
    _add_outdoor(p)
    p.add_argument("--jobs", type=int, default=0,
                   help="frames rendered at once, in separate processes (0: min(4, cores))")
    p.add_argument("-o", "--output", type=Path, required=True,
                   help="OUT.mp4 (H.264, needs imageio-ffmpeg) or a new/empty folder for "
                        "frame_00000.png ...; also writes OUT.json / FOLDER/animation.json")
    p.set_defaults(func=cmd_animate)


def cmd_animate(args):
    from sunlit.pipelines import outdoor
    from sunlit.pipelines.animate import animate
    req = AnimateRequest(mesh=args.mesh, height=args.height, path=args.path, output=args.output,
                         image=args.image, scene_dir=args.scene, max_size=args.max_size, up_axis=args.up,
                         material=_material(args), jobs=args.jobs, **_options(args))
    rec = animate(req, outdoor)
    t = rec["timings"]
    _say(f"wrote {args.output} ({rec['frames']} frames at {rec['fps']:g} fps) in {t['total']:.1f} s "
         f"(estimate {t['estimate']:.1f} s, frames {t['render']:.1f} s on {rec['jobs']} processes)")
    return 0


def _add_sun(sub):
    p = sub.add_parser(
        "sun", help="estimate the sun direction from the shadows in a photo",
        description="Estimate the sun direction (projective-shading paper §3.1.2): sunlit and "
                    "shadowed pixels from the shading, an initial direction (the envmap's "
                    "brightest direction, or a search over directions for the one whose "
                    "screen-space sun visibility explains the shadows), refined with the straight "
                    "shadow edges of normal-aligned occluders. Prints the estimate as JSON; with "
                    "-o draws the edges used (inliers red, the rest cyan) and the direction.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("image", nargs="?", type=Path, help="the photograph; default: the scene folder's image")
    p.add_argument("--scene", type=Path, metavar="DIR", required=True,
                   help="scene folder with camera.json, depth.exr, normal.exr, shading.exr "
                        "(envmap.exr used when present)")
    p.add_argument("--at", type=numbers(2, "COL,ROW"), metavar="COL,ROW",
                   help="a pixel on the receiving plane (default: the lowest-middle pixel with depth)")
    p.add_argument("--max-size", type=int, metavar="PX", help="work at a long side of at most PX pixels")
    p.add_argument("--no-refine", action="store_true", help="report the initial direction only")
    p.add_argument("--sun-side", choices=["left", "right"],
                   help="the best hypothesis (the estimate or a rival) with the sun on this side of the view")
    p.add_argument("-o", "--output", type=Path, metavar="overlay.png", help="draw the edges and direction")
    p.set_defaults(func=cmd_sun)


def cmd_sun(args):
    from sunlit.pipelines.sun import estimate_sun_cli
    if args.at is not None:
        check_numbers("--at", args.at, 2, "COL,ROW (pixels)")
    max_size = None if args.max_size is None else check_number("--max-size", args.max_size, 16, MAX_SIZE_PX,
                                                                 integer=True)
    record = estimate_sun_cli(args.image, args.scene, at=args.at, refine=not args.no_refine,
                              overlay=args.output, max_size=max_size, sun_side=args.sun_side)
    print(json.dumps(record, indent=2))
    return 0


def _add_calibrate(sub):
    p = sub.add_parser(
        "calibrate", help="camera focal length, floor normal, horizon and room layout from a photo",
        description="Calibrate a single photo from its straight lines: LSD segments, vanishing "
                    "points (RANSAC), the focal length from two orthogonal ones, the vertical one "
                    "giving the floor normal and the horizon; then a box layout (floor, walls, "
                    "ceiling) for depth and normals. Prints JSON (SPEC camera frame); -o draws the "
                    "lines by direction, the horizon and the layout; --scene-out writes a scene "
                    "folder (image, camera.json, depth.exr, normal.exr) for --scene.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("image", type=Path, help="the photograph (PNG/JPEG sRGB, or EXR linear)")
    p.add_argument("--max-size", type=int, metavar="PX", help="work at a long side of at most PX pixels")
    _add_photo_only(p, models=False)
    p.add_argument("-o", "--output", type=Path, metavar="overlay.png", help="draw lines, horizon, layout")
    p.add_argument("--scene-out", type=Path, metavar="DIR", help="write a SPEC scene folder")
    p.set_defaults(func=cmd_calibrate)


def _photo(args) -> tuple:
    photo = PhotoOptions(camera_height=args.camera_height, height_refs=parse_height_refs(vars(args).get("height_refs")),
                         fov_deg=args.fov, K=args.K)
    max_size = None if args.max_size is None else check_number("--max-size", args.max_size, 16, MAX_SIZE_PX,
                                                                 integer=True)
    return photo, max_size


def cmd_calibrate(args):
    from sunlit.pipelines.photo_cli import calibrate_cli
    photo, max_size = _photo(args)
    rec = calibrate_cli(args.image, photo, overlay=args.output, scene_out=args.scene_out, max_size=max_size)
    print(json.dumps(rec, indent=2))
    return 0


def _add_decompose(sub):
    p = sub.add_parser(
        "decompose", help="albedo and shading (sun and environment parts) of a photo, no learned weights",
        description="Intrinsic decomposition I = A * S of one photo. sun_matte: sunlit patches per "
                    "surface are found (two light levels), matted by closed-form matting, their "
                    "sun/shadow ratio measured across the boundary; the shadow-free rest goes "
                    "through colour Retinex. retinex: the plain baseline. Writes albedo.exr, "
                    "shading.exr (and shading_sun.exr, shading_env.exr) and the image into DIR as "
                    "a SPEC scene folder, plus decomposition.png (photo | albedo | shading | sun "
                    "matte). The scale of A and S is not observable: the 90th percentile of the "
                    "albedo's largest channel is set to 0.8.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("image", type=Path, nargs="?", help="the photograph; default: the scene folder's image")
    p.add_argument("--scene", type=Path, metavar="DIR",
                   help="scene folder whose normal.exr gives the surfaces (else a layout is estimated)")
    p.add_argument("--method", choices=["sun_matte", "retinex"], default="sun_matte")
    p.add_argument("--max-size", type=int, metavar="PX", help="work at a long side of at most PX pixels")
    _add_photo_only(p, models=False)
    p.add_argument("-o", "--output", type=Path, required=True, metavar="DIR", help="folder to write")
    p.set_defaults(func=cmd_decompose)


def cmd_decompose(args):
    from sunlit.pipelines.photo_cli import decompose_cli
    if args.image is None and args.scene is None:
        raise ParameterError("give the photo (IMAGE) or --scene DIR")
    photo, max_size = _photo(args)
    rec = decompose_cli(args.image, args.output, scene_dir=args.scene, method=args.method, photo=photo,
                        max_size=max_size)
    print(json.dumps(rec, indent=2))
    return 0


def _add_lights(sub):
    p = sub.add_parser(
        "lights", help="light sources (sun, lamps) of a scanned room or an HDR panorama, as a lights file",
        description="Light-source paper §4.1-4.2. A scan folder (mesh, frames.json with each frame's "
                    "K and cam_from_world or an undistorted COLMAP model, optional 16-bit depth PNGs; "
                    "docs/SPEC.md): the frames are "
                    "linearised, every mesh vertex is reprojected into every frame (depth test), the "
                    "per-frame exposures and vertex radiance solved (Eqs. 1-2), a panorama of the relit "
                    "mesh rendered from the capture pose nearest the mesh's centre, point lights detected "
                    "on its illuminance map (Eq. 3: blur, peak, flood fill, ellipse cone, spherical "
                    "Gaussian fit) and placed with its distance map, and the sun found among the frames' "
                    "depth-less (window) pixels. One HDR panorama (.hdr/.exr, 2:1): the same detection; "
                    "the brightest light is reported as the sun, the rest as distant lights. Writes the "
                    "lights file (JSON, docs/SPEC.md 'A lights file'), which sunlit insert --lights reads.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("source", type=Path, help="a scan folder, or an equirectangular HDR panorama")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="lights.json", help="the lights file")
    p.add_argument("--overlay", type=Path, metavar="lights.png",
                   help="draw the panorama with each light's ellipse and rank (the file's order; yellow: "
                        "the directional light / sun)")
    p.add_argument("--panorama-out", type=Path, metavar="pano.exr",
                   help="write the panorama the lights were found on (scans: the relit mesh)")
    p.add_argument("--response", metavar="GAMMA|FILE",
                   help="inverse camera response: a gamma (codes ** GAMMA) or a table file (one value per "
                        "code, columns per channel); default: the sRGB curve. Also lets an LDR panorama "
                        "be used (its lights are then lower bounds)")
    p.add_argument("--max-lights", type=int, default=16, metavar="N", help="report at most N lights")
    p.add_argument("--panorama-width", type=int, default=1024, metavar="PX",
                   help="width of a scan's panorama (height = width / 2)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_lights)


def cmd_lights(args):
    from sunlit.pipelines.lights import lights_cli
    rec = lights_cli(args.source, args.output, overlay=args.overlay, panorama_out=args.panorama_out,
                     response=args.response, max_lights=args.max_lights, panorama_width=args.panorama_width,
                     progress=not args.no_progress)
    kinds = [r["type"] for r in rec["lights"]]
    counts = ", ".join(f"{kinds.count(k)} {k}" for k in dict.fromkeys(kinds))
    _say(f"wrote {args.output}: {len(kinds)} lights ({counts}) in {rec['timings']['total']:.1f} s")
    return 0


def _add_edit(sub):
    p = sub.add_parser(
        "edit", help="recolour a material or warm the sun in a view of `sunlit intrinsics` layers",
        description="Multi-view paper §8: one view of a layers folder rebuilt as R (S_sun + S_sky + S_ind) with "
                    "the material under a mask given a new mean colour (its texture and its shadows kept) and / "
                    "or the sun's colour moved towards a low sun's (its brightness kept; the sky left alone). "
                    "With no change the result is the photo itself.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("layers", type=Path, help="the layers folder written by `sunlit intrinsics -o`")
    p.add_argument("--view", required=True, metavar="A.jpg", help="the decomposed photo to edit")
    p.add_argument("--recolour", type=Path, metavar="MASK.png",
                   help="the material: a mask the size of the view (white = the material, grey blends)")
    p.add_argument("--albedo", type=numbers(3, "R,G,B"), metavar="R,G,B",
                   help="the material's new mean reflectance, linear, each in (0, 1]")
    p.add_argument("--sunset", type=float, metavar="AMOUNT",
                   help="0-1: how far the sun's colour moves towards that of a low sun (about 3000 K)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.png",
                   help="the edited view (PNG / JPEG: sRGB; EXR: linear)")
    p.set_defaults(func=cmd_edit)


def cmd_edit(args):
    from sunlit.pipelines.rich_intrinsics import edit_view
    done = edit_view(args.layers, args.view, args.output, mask=args.recolour, albedo=args.albedo,
                     sunset=args.sunset)
    _say(f"wrote {args.output}: {', '.join(k for k in done if k != 'view')} on {args.view}")
    return 0


VISIBILITY_DEFAULT = "meanshift"


def _add_intrinsics(sub):
    p = sub.add_parser(
        "intrinsics", help="reflectance, sun, sky and indirect layers of a few photos of a sunlit scene",
        description="Multi-view paper: structure from motion (COLMAP on the CPU) on the photos, PCA normals "
                    "and a Poisson proxy, sun / sky / indirect light at the points by ray casting against "
                    "the proxy and the light probe (§5), then per chosen view the points' illumination "
                    "propagated over the image (§7.1) and split into sun, sky and indirect by matting "
                    "(§7.2); the points' sun visibility from the proxy's shadow rays, optionally refined by §6's "
                    "mean-shift on candidate reflectance curves. The points are densified on the CPU (optical "
                    "flow between neighbouring views, triangulated). Not built yet: the sky fit without a "
                    "probe, the gray-card calibration, the sun's direction from the views' shadows. "
                    "Writes per view reflectance.exr, sun.exr, sky.exr, indirect.exr, layers.png and a SPEC "
                    "scene folder (sunlit insert --scene runs on it), plus points.ply, proxy.ply, record.json.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("photos", type=Path, help="folder of 10-30 photos of the scene at one time of day")
    env = p.add_mutually_exclusive_group(required=True)
    env.add_argument("--envmap", type=Path, metavar="probe.exr",
                     help="the light probe: an equirectangular HDR map in the camera space of the reference view "
                          "(SPEC axes)")
    env.add_argument("--sky", choices=["perez"],
                     help="no probe: a Perez sky fitted to the sky pixels of all the views (the appendix's "
                          "suggested extension), the distant ground below the horizon as the ground points' "
                          "median colour")
    sun = p.add_mutually_exclusive_group(required=True)
    sun.add_argument("--sun-dir", type=numbers(3, "X,Y,Z"), metavar="X,Y,Z",
                     help="the direction towards the sun in the reference view's camera space")
    sun.add_argument("--sun", choices=["auto"],
                     help="auto: the sun whose shadows, cast by the proxy, best match the bright and dark "
                          "points the photos show")
    p.add_argument("--sun-irradiance", metavar="E|R,G,B",
                   help="the sun's irradiance on a facing surface (the probe's units; one number or RGB), as "
                        "a gray card in the sun gives it; default: measured on the reconstructed ground in "
                        "sun and in shadow")
    p.add_argument("--views", metavar="A.png,B.png", help="the photos to decompose (default: all registered)")
    p.add_argument("--reference-view", metavar="A.png",
                   help="the photo whose camera space --envmap and --sun-dir are in (default: the first by name)")
    p.add_argument("--colmap", type=Path, metavar="MODEL_DIR",
                   help="an existing COLMAP model of the photos (text or binary) instead of running SfM")
    p.add_argument("--max-size", type=int, default=1600, metavar="PX", help="feature extraction at most PX pixels")
    p.add_argument("--sfm-threads", type=int, default=1, metavar="N",
                   help="COLMAP's threads (default 1: the same photos give the same model; -1: all cores, "
                        "about 1.6x faster on two cores, but each run gives a slightly different model)")
    p.add_argument("--rays", type=int, default=64, metavar="N", help="hemisphere rays per point (§5)")
    p.add_argument("--visibility", choices=["proxy", "meanshift"], default=VISIBILITY_DEFAULT,
                   help="the points' sun visibility: the proxy's shadow rays, or those refined by §6's mean-shift "
                        "(docs/benchmarks.md measures both)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="DIR", help="the layers folder to write")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_intrinsics)


def cmd_intrinsics(args):
    from sunlit.pipelines.rich_intrinsics import IntrinsicsRequest, decompose_views
    check_number("--max-size", args.max_size, 64, MAX_SIZE_PX, integer=True)
    check_number("--rays", args.rays, 4, 4096, integer=True)
    E = None
    if args.sun_irradiance is not None:
        try:
            E = tuple(float(v) for v in args.sun_irradiance.split(","))
        except ValueError:
            E = ()
        if len(E) not in (1, 3):
            raise ParameterError(f"--sun-irradiance must be E or R,G,B, got {args.sun_irradiance!r}")
        E = tuple(check_number("--sun-irradiance", v, 0, 1e9, lo_open=True) for v in E)
    if args.sfm_threads == 0 or args.sfm_threads < -1:
        raise ParameterError(f"--sfm-threads must be -1 (all cores) or at least 1, got {args.sfm_threads}")
    views = None if args.views is None else tuple(v.strip() for v in args.views.split(",") if v.strip())
    req = IntrinsicsRequest(photos=args.photos, output=args.output, envmap=args.envmap,
                            sun_dir=None if args.sun == "auto" else args.sun_dir,
                            views=views, sun_irradiance=E, colmap=args.colmap,
                            reference_view=args.reference_view, max_size=args.max_size,
                            sfm_threads=args.sfm_threads, rays=args.rays,
                            refine_visibility=args.visibility == "meanshift", progress=not args.no_progress)
    rec = decompose_views(req)
    _say(f"wrote {args.output}: {len(rec['views'])} views from {len(rec['registered'])} registered photos, "
         f"{rec['points']} points")
    return 0


def _add_demo(sub):
    p = sub.add_parser(
        "demo", help="render an example sunlit scene and insert the bundled bunny into it",
        description="Renders a small sunlit courtyard with Cycles (photo plus exact depth, "
                    "normals, albedo, shading, envmap and sun: a SPEC scene folder), inserts the "
                    "bundled Stanford bunny where the pergola's shadows cross, and writes the "
                    "composite beside a fully path-traced ground truth.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("-o", "--output", type=Path, default=Path("sunlit-demo"), metavar="DIR",
                   help="folder for the scene, the composite and the comparison")
    p.add_argument("--size", type=int, default=320, help="image width in pixels (height 3/4 of it)")
    p.add_argument("--samples", type=int, default=32, help="path-tracing samples")
    p.add_argument("--no-ground-truth", action="store_true", help="skip the ground-truth render")
    p.set_defaults(func=cmd_demo)


def cmd_demo(args):
    from sunlit.bench.demo import run_demo
    check_number("--size", args.size, 32, 4096, integer=True)
    check_number("--samples", args.samples, 1, MAX_SAMPLES, integer=True)
    summary = run_demo(args.output, size=args.size, samples=args.samples,
                       ground_truth=not args.no_ground_truth, say=_say)
    print(json.dumps(summary, indent=2))
    return 0


def _add_studio(sub):
    p = sub.add_parser(
        "studio", help="the insertion workflow in the browser (place, draw sun lines, preview, render)",
        description="Serve a local web app: open a photo or scene folder, see what sunlit estimates "
                    "(calibration lines by vanishing direction, horizon, layout, openings, the sun's "
                    "direction and the shadow edges it used, the sunlit mask, the shadow matte), click "
                    "where the object stands, drag sun lines (occluder point -> its shadow), paint "
                    "scribbles and material strokes, get a preview in seconds and the final render "
                    "with its composite, mask, JSON, envmap and .blend. Every run is a `sunlit insert` "
                    "run; the page shows its command line. Without PHOTO it opens the bundled example "
                    "(rendered once). Paths are only served from under --root.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("target", nargs="?", type=Path, metavar="PHOTO|SCENE_DIR",
                   help="what to open first (default: the bundled example courtyard)")
    p.add_argument("--port", type=int, default=8765, help="TCP port")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind; anything but a loopback address is reachable from the network "
                        "(a warning says so)")
    p.add_argument("--root", type=Path, help="the folder photos, scene folders and meshes are served from "
                                             "(default: PHOTO's folder, else the current folder)")
    p.add_argument("--out", type=Path, help="where sessions, previews and renders go "
                                            "(default: ROOT/sunlit-studio)")
    p.add_argument("--max-upload-mb", type=float, default=64, help="largest upload")
    p.set_defaults(func=cmd_studio)


def cmd_studio(args):
    from sunlit.studio.app import serve
    check_number("--port", args.port, 1, 65535, integer=True)
    check_number("--max-upload-mb", args.max_upload_mb, 0.001, 1e5)
    return serve(args.target, host=args.host, port=args.port, root=args.root, out=args.out,
                 max_upload=int(args.max_upload_mb * 2**20), say=_say)


# bench run ablations: (flag's dest, its value when set, the option it sets, the run's tag, methods it fits)
ABLATIONS = [
    ("shadow_refine", lambda v: v != "auto", "shadow_refine", lambda v: f"shadow{v}", None),
    ("no_envmap_calibration", bool, "calibrate_envmap", lambda v: "nocalib", None),
    ("unseen_fill", lambda v: v != "room", "unseen_fill", lambda v: f"unseen{v}", ("projective",)),
    ("near_field", lambda v: v != "room", "near_field", lambda v: f"near{v}", None),
    ("oracle_scale", bool, "oracle_scale", lambda v: "oraclescale", None),
    ("decomposition", lambda v: v != "sun_matte", "decomposition", lambda v: v, None),
    ("no_sky_sun", bool, "sky_sun", lambda v: "noskysun", ("outdoor",)),
    ("plane_photo", bool, "plane_reflects_photo", lambda v: "planephoto", ("outdoor",)),
    ("user_sun_lines", bool, "user_sun_lines", lambda v: "sunlines", ("outdoor", "projective")),
    ("user_height_refs", bool, "user_height_refs", lambda v: "heightrefs", ("outdoor", "projective")),
    ("shadows", lambda v: v != "sunlight_map", "shadows", lambda v: v, ("outdoor",)),
    ("full_frame", bool, "full_frame", lambda v: "fullframe", None),
    ("adaptive_threshold", lambda v: v > 0, "adaptive_threshold", lambda v: f"adaptive{v:g}", None),
]


def _command_group(sub, name: str, help: str, description: str):
    """A command with subcommands (``bench``, ``dataset``): the parser and its subparsers;
    without a subcommand it prints its help and exits 2."""
    p = sub.add_parser(name, help=help, description=description)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])
    return p, p.add_subparsers(dest=f"{name}_command", metavar="SUBCOMMAND", parser_class=Parser)


def _add_bench(sub):
    p, bsub = _command_group(sub, "bench", "make benchmark cases with ground truth, and score methods on them",
                             "Ground-truth benchmark (LightSOC-style synthetic sunlit rooms).")
    m = bsub.add_parser(
        "make", help="render benchmark cases (scene folders + path-traced insertions)",
        description="Render N procedural sunlit rooms as SPEC scene folders, each with the fully "
                    "path-traced insertion of an object near a real shadow edge (kept apart in "
                    "gt/ for scoring). Existing cases are kept, so an interrupted run resumes. "
                    "About 1-2 minutes per case at 512 px on 2 cores.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    m.add_argument("out", type=Path, help="benchmark folder to create or extend")
    m.add_argument("--cases", type=int, default=40, help="number of cases")
    m.add_argument("--seed", type=int, default=0, help="random seed (case i uses [seed, i])")
    m.add_argument("--kind", choices=["indoor", "outdoor", "outdoor-wild", "scan", "multiview"], default="indoor",
                   help="outdoor-wild: outdoor scenes under skies other than the Perez sky the outdoor method "
                        "fits (Hosek-Wilkie, single and multiple scattering), half partly cloudy, half seen "
                        "through a camera response other than sRGB (an 8-bit photo); "
                        "scan: rooms filmed on a walk-through (mesh, auto-exposed frames, poses, depth) with "
                        "their true lights and exposures, for `sunlit lights` and `bench run --method lights`; "
                        "multiview: sunlit courtyards photographed from 12 views in an arc, with each view's "
                        "true reflectance, sun, sky and indirect layers, cameras and a light probe")
    m.add_argument("--res", type=int, help="image width (height is 3/4 of it); default 512, scans 320")
    m.add_argument("--samples", type=int, help="path-tracing samples (denoised); default 32, scans 16")
    m.add_argument("--frames", type=int, default=40, help="scans: frames on the walk-through (plus up to 3 "
                                                          "looking at the sun through the window)")
    m.add_argument("--meshes", type=Path, metavar="DIR", help="extra meshes to insert (OBJ/PLY/STL/glTF)")
    m.set_defaults(func=cmd_bench_make)
    r = bsub.add_parser(
        "run", help="score a method on benchmark cases (SSIM/MSE, shadows, sun error, timings)",
        description="Run an insertion method on every case of DIR in a mode (what the method is "
                    "given: given = every map, intrinsics = photo, camera, depth, normal, albedo, "
                    "shading; geometry = photo, camera, depth, normal; image = the photo) and score "
                    "it against the path-traced insertions. Writes DIR/results/METHOD-MODE/ "
                    "(results.md/.csv/.json, contact_sheet.png) and DIR/results/summary.md.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    r.add_argument("dir", type=Path, help="benchmark folder made by `sunlit bench make`")
    r.add_argument("--method", default="projective", choices=["projective", "outdoor", "envmap", "texture", "lights"],
                   help="lights: `sunlit lights` on scan cases (bench make --kind scan), scored for detection, "
                        "sun direction, positions, intensities and exposures (--mode and --samples unused)")
    r.add_argument("--mode", default="given", choices=["given", "intrinsics", "geometry", "image"])
    r.add_argument("--samples", type=int, default=32, help="path-tracing samples per insertion")
    r.add_argument("--limit", type=int, help="score only the first N cases")
    r.add_argument("--jobs", type=int, default=1,
                   help="cases in parallel processes, the cores split between them "
                        "(each render already uses every core)")
    r.add_argument("--fresh", action="store_true",
                   help="re-render every case (by default results of an earlier run with the "
                        "same samples are reused)")
    g = r.add_argument_group("ablations (each writes METHOD-MODE-TAG)")
    g.add_argument("--shadow-refine", choices=["auto", "global", "none"], default="auto",
                   help="shadow refinement step 1 (tag shadowVALUE)")
    g.add_argument("--no-envmap-calibration", action="store_true", help="given envmaps used as they are (nocalib)")
    g.add_argument("--unseen-fill", choices=["room", "mean"], default="room",
                   help="projective, envmap estimated: the unseen directions' fill (tag unseenVALUE)")
    g.add_argument("--near-field", choices=list(NEAR_FIELDS), default="room",
                   help="what reflections and refractions see (tag nearVALUE)")
    g.add_argument("--decomposition", choices=["sun_matte", "retinex"], default="sun_matte",
                   help="geometry/image modes: the intrinsic decomposition (tag VALUE)")
    g.add_argument("--oracle-scale", action="store_true",
                   help="diagnostic, image mode: give the true camera height (from the case's depth) as "
                        "--camera-height, to separate the metric-scale error (oraclescale)")
    g.add_argument("--user-height-refs", action="store_true",
                   help="image mode: give --height-refs as a user would click them (heightrefs): up to two "
                        "vertical edges of the room (walls, furniture) from the floor to 0.5-2.2 m, their "
                        "heights to the centimetre")
    g.add_argument("--user-sun-lines", action="store_true",
                   help="give --sun-lines as a user would draw them, clicked to the pixel (sunlines): "
                        "outdoor method, a 1.5 m pole at the insertion point and its shadow; projective, "
                        "two points in the sun on occluders and their shadows' points on the floor (image "
                        "mode: occluders on the walls, which the layout has depth for)")
    g.add_argument("--no-sky-sun", action="store_true",
                   help="outdoor method: the automatic sun from the shadows alone (noskysun)")
    g.add_argument("--plane-photo", action="store_true",
                   help="outdoor method: reflections and refractions see the photo's ground (planephoto)")
    g.add_argument("--shadows", choices=["sunlight_map", "texture"], default="sunlight_map",
                   help="outdoor method: real shadows on the object (tag texture)")
    g.add_argument("--full-frame", action="store_true", help="path-trace every pixel (fullframe)")
    g.add_argument("--adaptive-threshold", type=float, default=0.0, metavar="T",
                   help="Cycles adaptive sampling threshold (adaptiveT)")
    r.set_defaults(func=cmd_bench_run)


def cmd_bench_make(args):
    from sunlit.bench.make import make_benchmark
    check_number("--cases", args.cases, 1, 100_000, integer=True)
    check_number("--seed", args.seed, 0, MAX_SEED, integer=True)
    scan = args.kind == "scan"
    args.res = args.res if args.res is not None else (320 if scan else 512)
    args.samples = args.samples if args.samples is not None else (16 if scan else 32)
    if scan:
        from sunlit.bench.scans import make_scan_benchmark
        check_number("--res", args.res, 32, 4096, integer=True)
        check_number("--samples", args.samples, 1, MAX_SAMPLES, integer=True)
        check_number("--frames", args.frames, 4, 10_000, integer=True)
        summary = make_scan_benchmark(args.out, args.cases, seed=args.seed, res=args.res, samples=args.samples,
                                      frames=args.frames, say=_say)
        print(json.dumps(summary, indent=2))
        return 0
    check_number("--res", args.res, 32, 8192, integer=True)
    check_number("--samples", args.samples, 1, MAX_SAMPLES, integer=True)
    summary = make_benchmark(args.out, args.cases, seed=args.seed, kind=args.kind, res=args.res,
                             samples=args.samples, meshes_dir=args.meshes, say=_say)
    print(json.dumps(summary, indent=2))
    return 0


def cmd_bench_run(args):
    from sunlit.bench.run import run_benchmark
    check_number("--samples", args.samples, 1, MAX_SAMPLES, integer=True)
    check_number("--jobs", args.jobs, 1, 256, integer=True)
    if args.limit is not None:
        check_number("--limit", args.limit, 1, 1_000_000, integer=True)
    if args.method == "lights":
        from sunlit.bench.scans import run_scan_benchmark
        summary = run_scan_benchmark(args.dir, limit=args.limit, say=_say)
        print(json.dumps(summary, indent=2))
        return 0
    options, tags = {}, []
    for dest, is_set, option, tag, fits in ABLATIONS:
        value = getattr(args, dest)
        if not is_set(value):
            continue
        if fits is not None and args.method not in fits:
            raise ParameterError(f"--{dest.replace('_', '-')} is an option of --method {' / '.join(fits)}")
        options[option] = (not value) if dest.startswith("no_") else value
        tags.append(tag(value))
    summary = run_benchmark(args.dir, args.method, args.mode, samples=args.samples, limit=args.limit,
                            jobs=args.jobs, fresh=args.fresh, say=_say, options=options,
                            tag="-".join(tags) or None)
    print(json.dumps(summary, indent=2))
    return 0


def _add_dataset(sub):
    _, dsub = _command_group(sub, "dataset", "synthetic training data in scanned rooms (BOP + COCO)",
                             "Objects dropped with physics onto scanned rooms, lit with the lights found in each "
                             "scan and exposed like each frame, composited into the real frames, annotated in BOP "
                             "format (6D poses, masks, boxes) and COCO.")
    m = dsub.add_parser(
        "make", help="make (or resume) a dataset",
        description="For every scan under --scans (sub-folders in the `sunlit lights` scan format, e.g. the "
                    "cases of `sunlit bench make --kind scan`): its lights.json (else `sunlit lights` runs on "
                    "it), --frames-per-scan frames, each with objects dropped by rigid-body physics onto free "
                    "floor and table areas in view, rendered with the scan as a shadow catcher, the frame's "
                    "exposure applied, composited into the frame. A rerun of the same command skips the frames "
                    "that exist (resume after a crash); a folder holding a different dataset is refused.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    m.add_argument("--scans", type=Path, required=True, metavar="DIR", help="folder of scan folders")
    m.add_argument("--objects", type=Path, required=True, metavar="DIR",
                   help="folder of object meshes (.ply/.obj/.stl/.glb/.gltf; glTF keeps its PBR materials)")
    m.add_argument("-o", "--output", type=Path, required=True, metavar="DIR", help="the dataset folder")
    m.add_argument("--frames-per-scan", type=int, default=50, help="images per scan")
    m.add_argument("--objects-per-frame", default="3-8", metavar="MIN-MAX", help="objects dropped per image")
    m.add_argument("--units", choices=["m", "cm", "mm"], default="m", help="units of the object meshes")
    m.add_argument("--lights", choices=["detected", "fixed"], default="detected",
                   help="fixed: a default point light and sky (the paper's old dataset)")
    m.add_argument("--exposure", choices=["from-lights", "none"], default="from-lights",
                   help="multiply the render by each frame's exposure from the lights file")
    m.add_argument("--room", choices=["measured", "lambertian"], default="measured",
                   help="what the objects see of the room: its measured radiance (the relit scan), or a grey "
                        "Lambertian room lit by the detected lights alone (an ablation)")
    m.add_argument("--samples", type=int, default=32, help="path-tracing samples per image (denoised)")
    m.add_argument("--jobs", type=int, default=1, help="images rendered in parallel processes")
    m.add_argument("--threads", type=int, help="Cycles threads per image (default: cores / jobs); "
                                               "with --ray the CPUs each task asks for")
    m.add_argument("--ray", metavar="ADDRESS", help="run the images as Ray tasks: local (start Ray here), auto "
                                                   "(join this machine's cluster) or HOST:PORT of a head")
    m.add_argument("--seed", type=int, default=0, help="random seed: same seed, same dataset")
    m.add_argument("--no-progress", action="store_true", help="no progress bar")
    m.set_defaults(func=cmd_dataset_make)
    c = dsub.add_parser("check", help="validate a BOP dataset",
                        description="Check every file: sizes, ids, counts and boxes against the masks, the model "
                                    "projected with its pose against its mask (IoU >= 0.9), depth against the "
                                    "posed model, the COCO file. Exit status 1 when a problem is found.")
    c.add_argument("dir", type=Path, help="the dataset folder")
    c.add_argument("--limit", type=int, help="check only the first N images of each chunk")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")
    c.set_defaults(func=cmd_dataset_check)
    s = dsub.add_parser("show", help="contact sheet of a dataset (masks, boxes, axes)",
                        description="The first images with each visible mask tinted, its box and the model's axes "
                                    "(x red, y green, z blue) projected with its annotated pose.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    s.add_argument("dir", type=Path, help="the dataset folder")
    s.add_argument("-o", "--output", type=Path, required=True, help="the sheet (.png / .jpg)")
    s.add_argument("--count", type=int, default=12, help="images on the sheet")
    s.add_argument("--columns", type=int, default=4, help="images per row")
    s.add_argument("--width", type=int, default=320, help="width of each image on the sheet")
    s.set_defaults(func=cmd_dataset_show)


def cmd_dataset_make(args):
    from sunlit.pipelines.dataset import DatasetOptions, make_dataset, parse_range
    check_number("--frames-per-scan", args.frames_per_scan, 1, 1_000_000, integer=True)
    check_number("--samples", args.samples, 1, MAX_SAMPLES, integer=True)
    check_number("--jobs", args.jobs, 1, 256, integer=True)
    check_number("--seed", args.seed, 0, MAX_SEED, integer=True)
    lo, hi = parse_range(args.objects_per_frame)
    threads = args.threads if args.threads is not None else max(1, (os.cpu_count() or 1) // args.jobs)
    check_number("--threads", threads, 1, 1024, integer=True)
    opts = DatasetOptions(frames_per_scan=args.frames_per_scan, objects_min=lo, objects_max=hi, seed=args.seed,
                          lights=args.lights, exposure=args.exposure, samples=args.samples, threads=threads,
                          units=args.units, room=args.room)
    summary = make_dataset(args.scans, args.objects, args.output, opts, jobs=args.jobs, ray=args.ray,
                           progress=not args.no_progress, say=_say)
    print(json.dumps(summary, indent=2))
    return 0


def cmd_dataset_check(args):
    from sunlit.pipelines.dataset import check_dataset
    report = check_dataset(args.dir, limit=args.limit, progress=not args.no_progress)
    for line in report["problems"][:50]:
        print(f"sunlit: problem: {line}", file=sys.stderr)
    report["problems_count"] = len(report.pop("problems"))
    print(json.dumps(report, indent=2))
    return 1 if report["problems_count"] else 0


def cmd_dataset_show(args):
    from sunlit.io.images import write_picture
    from sunlit.pipelines.dataset import draw_dataset
    check_number("--count", args.count, 1, 10_000, integer=True)
    check_number("--columns", args.columns, 1, 100, integer=True)
    check_number("--width", args.width, 32, 4096, integer=True)
    write_picture(args.output, draw_dataset(args.dir, count=args.count, columns=args.columns, width=args.width))
    _say(f"wrote {args.output}")
    return 0


def _say(msg):
    print(f"sunlit: {msg}", file=sys.stderr, flush=True)


def _show_warning(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, SunlitWarning):
        print(f"sunlit: warning: {message}", file=sys.stderr, flush=True)
    else:
        _default_showwarning(message, category, filename, lineno, file, line)


_default_showwarning = warnings.showwarning


def build_parser():
    parser = Parser(
        prog="sunlit",
        description="Estimate how a photographed scene is lit (sun, sky, environment, shadows) "
                    "and insert virtual 3D objects with consistent shadows.")
    parser.add_argument("--version", action="version", version=f"sunlit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for add in (_add_insert, _add_animate, _add_sun, _add_calibrate, _add_decompose, _add_intrinsics, _add_edit,
                _add_lights,
                _add_demo,
                _add_bench, _add_dataset, _add_studio):
        add(sub)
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
    warnings.showwarning = _show_warning
    try:
        return args.func(args)
    except BaseException as exc:
        if stopping():               # the signal guard is ending the process: its exit status, not this error
            wait_for_exit()
        if isinstance(exc, SunlitError):
            print(f"sunlit: error: {exc}", file=sys.stderr)
            return 2
        if isinstance(exc, KeyboardInterrupt):
            print("sunlit: interrupted; nothing written", file=sys.stderr)
            return 130
        raise
    finally:
        remove_temporaries()
        warnings.showwarning = _default_showwarning


if __name__ == "__main__":
    sys.exit(main())
