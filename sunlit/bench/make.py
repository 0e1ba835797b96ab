"""``sunlit bench make``: generate benchmark cases with exact ground truth.

Each case ``OUT/case_NNN/`` holds

    scene/    a SPEC scene folder: image.exr (linear HDR), camera.json, depth, normal, albedo,
              shading, shading_sun, shading_env, envmap (from the insertion
              point, object absent; with ``--probe-sun`` the sun's disk drawn in, as a light
              probe shot in sunlight shows it), lighting.json (true sun direction/strength)
    gt/       kept apart for scoring only: insert.exr (the fully path-traced
              insertion, linear), insert.png, mask.png (visible object pixels),
              insert.json (pixel, height, object file, material, up axis); with
              ``--probe-sun`` also envmap_without_sun.exr (the render without the disk)
    case.json the generator's description of the room and the identity checks
              (I = A * S where albedo > 0.05, shading = shading_sun + shading_env); ``probe_sun``
              what was drawn (:func:`sunlit.bench.synthetic.probe_sun_disk`), null without it;
              ``profile`` (dev, wide: :mod:`sunlit.bench.wide`, cluttered: :func:`sunlit.bench.rooms.add_clutter`,
              or receivers: :mod:`sunlit.bench.receivers`) and ``scene_draw`` (what the wide, cluttered and
              receivers profiles drew); ``validity``, ``attempts`` and
              ``rejected_draws`` (below)

Before a case is rendered its draw is checked (:mod:`sunlit.bench.validity`:
the insertion pixel sees the floor, the object's footprint is clear, the sun
reaches the floor near it, the camera is inside the room) and a draw that
fails is drawn again from a new random stream (:func:`draw_case`), so every
case of every profile is valid; a case that passes on its first draw is the
case the generator made before the check existed.

``OUT/objects/`` holds the meshes the cases insert. Cases already made are
kept (the run resumes), so a large set can be generated once and cached.
Objects cycle through diffuse spheres, glossy, metallic and glass objects
and the meshes available (bundled bunny and Suzanne, plus ``--meshes DIR``).
"""
from __future__ import annotations

import json
import logging
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sunlit.bench.cases import kept_once_a_case_is_made, make_cases, write_complete
from sunlit.errors import ParameterError
from sunlit.io.atomic import atomic_write_json
from sunlit.io.images import write_exr, write_image, write_mask_png
from sunlit.io.scene_folder import write_scene_folder
from sunlit.scene.description import Material
from sunlit.validate import check_path

log = logging.getLogger(__name__)

MATERIALS = {
    "diffuse": lambda rng: Material(base_color=tuple(rng.uniform(0.35, 0.8, 3)), roughness=1.0, specular=0.0),
    "glossy": lambda rng: Material(base_color=tuple(rng.uniform(0.2, 0.8, 3)), roughness=float(rng.uniform(0.15, 0.3))),
    "metal": lambda rng: Material(base_color=tuple(rng.uniform(0.6, 0.95, 3)), metallic=1.0,
                                  roughness=float(rng.uniform(0.1, 0.3))),
    "glass": lambda rng: Material(base_color=(1.0, 1.0, 1.0), transmission=1.0, roughness=0.0, ior=1.45),
}
# (object, material) in the order cases cycle through them; spheres keep LightSOC's
# "at least three Lambertian spheres" share.
ROTATION = [("sphere", "diffuse"), ("bunny", "glossy"), ("sphere", "metal"), ("suzanne", "glass"),
            ("sphere", "diffuse"), ("suzanne", "metal"), ("sphere", "glass"), ("bunny", "diffuse"),
            ("sphere", "diffuse"), ("extra", "glossy")]
HEIGHTS = {"sphere": (0.25, 0.4), "bunny": (0.3, 0.45), "suzanne": (0.25, 0.35), "extra": (0.25, 0.45)}


def write_sphere_obj(path, n_lat=32, n_lon=64):
    """A unit-diameter UV sphere resting on y = 0 (+Y up), as OBJ."""
    verts = [(0.0, 1.0, 0.0)]
    for i in range(1, n_lat):
        th = np.pi * i / n_lat
        verts += [(0.5 * np.sin(th) * np.cos(2 * np.pi * j / n_lon), 0.5 + 0.5 * np.cos(th),
                   0.5 * np.sin(th) * np.sin(2 * np.pi * j / n_lon)) for j in range(n_lon)]
    verts.append((0.0, 0.0, 0.0))
    idx = lambda i, j: 2 + (i - 1) * n_lon + (j % n_lon)
    faces = [(1, idx(1, j + 1), idx(1, j)) for j in range(n_lon)]
    faces += [(idx(i, j), idx(i, j + 1), idx(i + 1, j + 1), idx(i + 1, j))
              for i in range(1, n_lat - 1) for j in range(n_lon)]
    last = len(verts)
    faces += [(last, idx(n_lat - 1, j), idx(n_lat - 1, j + 1)) for j in range(n_lon)]
    lines = ["v %.6f %.6f %.6f" % v for v in verts] + ["f " + " ".join(map(str, f)) for f in faces]
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)


def prepare_objects(out: Path, meshes_dir=None) -> dict:
    """Copy/make the meshes into OUT/objects; returns {name: [paths]}."""
    from sunlit.data import bundled_mesh
    obj_dir = out / "objects"
    obj_dir.mkdir(parents=True, exist_ok=True)
    sphere = obj_dir / "sphere.obj"
    if not sphere.exists():
        write_sphere_obj(sphere)
    data = bundled_mesh().parent
    found = {"sphere": [sphere]}
    for name, file in (("bunny", "bunny_lowres.ply"), ("suzanne", "suzanne.obj")):
        dst = obj_dir / file
        if not dst.exists():
            shutil.copy(data / file, dst)
        found[name] = [dst]
    extra = []
    if meshes_dir is not None:
        meshes_dir = Path(meshes_dir)
        if not meshes_dir.is_dir():
            raise ParameterError(f"--meshes {meshes_dir}: not a folder")
        files = [check_path("--meshes", f) for f in sorted(meshes_dir.iterdir())    # names Blender can open
                 if f.suffix.lower() in (".obj", ".ply", ".stl", ".glb", ".gltf") and f.stat().st_size < 5e6]
        for f in files:
            dst = obj_dir / f.name
            if not dst.exists():
                shutil.copy(f, dst)
            extra.append(dst)
    found["extra"] = extra or [obj_dir / "bunny_lowres.ply"]
    return found


def identity_checks(sf) -> dict:
    """SPEC's two identities on a generated case."""
    m = sf.albedo.mean(axis=2) > 0.05
    rel = np.abs(sf.albedo * sf.shading - sf.image)[m] / np.maximum(sf.image[m], 1e-4)
    split = np.abs(sf.shading - sf.shading_sun - sf.shading_env)
    return {"I_eq_AS_max_rel_err": float(rel.max()) if rel.size else 0.0,
            "I_eq_AS_ok": bool(rel.size == 0 or rel.max() <= 0.01),
            "shading_split_max_abs_err": float(split.max()),
            "shading_split_ok": bool(split.max() <= 1e-5)}


PROFILES = ("dev", "wide", "foliage", "cluttered", "receivers")
#: Draws of one case before ``bench make`` gives up on it (each a new random stream, :func:`draw_case`).
MAX_ATTEMPTS = 20


@dataclass
class CaseDraw:
    """What :func:`draw_case` drew for one case: the scene, the insertion pixel and object, and the
    validity check (:func:`sunlit.bench.validity.check_case`) of the draw kept."""
    spec: object
    pixel: tuple
    object_name: str
    mesh: Path
    material_kind: str
    material: Material
    height: float
    rotate_deg: float
    attempts: int
    validity: dict
    rejected: list = field(default_factory=list)     # the failed checks of the draws before it


def _draw_scene(rng, kind, profile, width, height, samples):
    if kind == "indoor":
        if profile == "receivers":
            from sunlit.bench.receivers import random_room_receivers
            return random_room_receivers(rng, width, height, samples)
        if profile == "wide":
            from sunlit.bench.wide import random_room_wide
            return random_room_wide(rng, width, height, samples)
        from sunlit.bench.rooms import random_room
        return random_room(rng, width, height, samples)
    if kind in ("outdoor", "outdoor-wild"):
        if profile == "wide":
            from sunlit.bench.wide import random_outdoor_wide
            return random_outdoor_wide(rng, width, height, samples, wild=kind == "outdoor-wild")
        from sunlit.bench.outdoor import random_outdoor
        return random_outdoor(rng, width, height, samples, wild=kind == "outdoor-wild")
    raise ParameterError(f"--kind must be indoor, outdoor or outdoor-wild, got {kind!r}")


def draw_case(index: int, seed: int, kind: str, res: int, samples: int, objects: dict, profile: str = "dev",
              max_attempts: int = MAX_ATTEMPTS) -> CaseDraw:
    """Draw case ``index`` (nothing rendered): the scene of ``kind`` and ``profile``, then the object
    (from :data:`ROTATION`), its material, height and turn, in that order from one random stream;
    kept if it passes the validity check, else drawn again. Attempt 0 draws from
    ``default_rng([seed, index])`` (the stream of every case made before the check existed),
    attempt ``a >= 1`` from ``default_rng([seed, index, a])``."""
    from sunlit.bench.validity import FOOTPRINT, check_case
    width, height = res, res * 3 // 4
    obj_name, mat_name = ROTATION[index % len(ROTATION)]
    rejected = []
    for attempt in range(max_attempts):
        rng = np.random.default_rng([seed, index] if attempt == 0 else [seed, index, attempt])
        spec, pixel = _draw_scene(rng, kind, profile, width, height, samples)
        choices = objects[obj_name]
        mesh = choices[int(rng.integers(len(choices)))]
        material = MATERIALS[mat_name](rng)
        h = float(rng.uniform(*HEIGHTS[obj_name]))
        rotate = float(rng.uniform(-60, 60))
        if profile == "receivers":      # a wall or step across the shadow's way, from a stream of its own
            from sunlit.bench.receivers import add_receiver_block
            add_receiver_block(np.random.default_rng([seed, index, attempt, 1]), spec, h, FOOTPRINT[obj_name])
        validity = check_case(spec, pixel, h, FOOTPRINT[obj_name], indoor=kind == "indoor")
        if validity["ok"]:
            if profile == "cluttered":        # the dev draw, then its clutter from a stream of its own
                from sunlit.bench.rooms import add_clutter
                spec.draw = {"profile": "cluttered", **add_clutter(spec, pixel, h, FOOTPRINT[obj_name])}
                validity = check_case(spec, pixel, h, FOOTPRINT[obj_name], indoor=True)
            return CaseDraw(spec, tuple(pixel), obj_name, mesh, mat_name, material, h, rotate, attempt + 1,
                            validity, rejected)
        log.info("case %d, draw %d fails the validity check (%s); drawing it again", index, attempt + 1,
                 ", ".join(validity["failed"]))
        rejected.append(validity["failed"])
    raise RuntimeError(f"case {index}: no valid draw in {max_attempts} attempts (seed {seed}, {kind}, {profile})")


def make_case(case_dir: Path, index: int, seed: int, kind: str, res: int, samples: int, objects: dict,
              probe_sun: bool = False, profile: str = "dev", run: dict | None = None):
    """Render case ``index`` into ``case_dir`` (complete or not at all: :func:`write_complete`); ``run``: the
    record of the run making it (:func:`sunlit.io.run_record.run_record`), kept in its case.json.
    Returns its identity checks."""
    return write_complete(case_dir, lambda tmp: _write_case(tmp, index, seed, kind, res, samples, objects,
                                                            probe_sun, profile, run))


def _write_case(tmp: Path, index: int, seed: int, kind: str, res: int, samples: int, objects: dict,
                probe_sun: bool = False, profile: str = "dev", run: dict | None = None) -> dict:
    from sunlit.bench.synthetic import probe_sun_disk, render_insertion_ground_truth, render_scene_folder
    width, height = res, res * 3 // 4
    drawn = draw_case(index, seed, kind, res, samples, objects, profile)
    spec, pixel = drawn.spec, drawn.pixel
    if spec.wild is not None:      # outdoor-wild and the wide profile's skies: baked by the renderer
        from sunlit.bench.outdoor import wild_sky_image
        spec.sky_model, spec.sky_image = "image", wild_sky_image(spec, spec.wild)
    wild = spec.wild
    sf = render_scene_folder(spec)
    checks = identity_checks(sf)
    sunless, probe = sf.envmap, None
    if probe_sun:                 # the probe as shot in sunlight: the sun's disk in it (drawn after the render)
        sf.envmap, probe = probe_sun_disk(spec, sunless)
    response = exposure = None
    if wild is not None and wild["response"] is not None:     # the photo as a camera other than sRGB saw it
        from sunlit.bench.outdoor import camera_response
        response = wild["response"]
        sf.image, exposure = camera_response(sf.image, response)
    # linear: I = A*S holds exactly (with a camera response: an 8-bit photo, and I = A*S no longer holds)
    write_scene_folder(tmp / "scene", sf, image_format="exr" if response is None else "png")
    obj_name, mat_name, mesh, material = drawn.object_name, drawn.material_kind, drawn.mesh, drawn.material
    h, rotate = drawn.height, drawn.rotate_deg
    gt, mask, M = render_insertion_ground_truth(spec, mesh, h, pixel, rotate_deg=rotate,
                                                material=material)
    if response is not None:      # the truth through the same camera
        gt, _ = camera_response(gt, response, exposure)
    (tmp / "gt").mkdir(parents=True, exist_ok=True)
    write_exr(tmp / "gt" / "insert.exr", gt)
    write_image(tmp / "gt" / "insert.png", gt)
    write_mask_png(tmp / "gt" / "mask.png", mask)
    if probe is not None:
        write_exr(tmp / "gt" / "envmap_without_sun.exr", sunless)
    rel_mesh = Path("..") / ".." / "objects" / mesh.name
    atomic_write_json(tmp / "gt" / "insert.json", {
        "pixel": list(pixel), "height": h, "object": str(rel_mesh), "object_name": obj_name,
        "up": "y", "rotate_deg": rotate, "material_kind": mat_name,
        "material": {"base_color": list(material.base_color), "roughness": material.roughness,
                     "metallic": material.metallic, "transmission": material.transmission,
                     "ior": material.ior, "specular": material.specular},
        "object_to_camera": M.tolist()})
    atomic_write_json(tmp / "case.json", {
        "index": index, "seed": seed, "kind": kind, "profile": profile, "size": [width, height], "samples": samples,
        "attempts": drawn.attempts, "validity": drawn.validity, "rejected_draws": drawn.rejected,
        "scene_draw": spec.draw,
        "floor": spec.floor_texture, "boxes": len(spec.boxes), "lamps": len(spec.lamps),
        "sun_direction_cam": spec.sun_direction_cam().tolist(), "checks": checks,
        "sun_irradiance_rgb": spec.sun_irradiance_rgb().tolist(), "up_cam": spec.up_cam().tolist(),
        "sky": ({"model": "perez", "turbidity": spec.sky_turbidity, "zenith_radiance": list(spec.sky_zenith)}
                if spec.sky_model == "perez" else dict(wild) if wild is not None
                else {"model": "gradient", "color": list(spec.sky_color)}),
        "camera_response": None if response is None else {**response, "exposure": exposure},
        "probe_sun": probe, **({"run": run} if run is not None else {})})
    return checks


def make_benchmark(out, cases: int, seed: int = 0, kind: str = "indoor", res: int = 512,
                   samples: int = 32, meshes_dir=None, progress: bool = True, probe_sun: bool = False,
                   profile: str = "dev", views: int = 12, run: dict | None = None) -> dict:
    """``cases`` cases of ``kind`` in ``out`` (the module docstring); ``views``: a multiview case's
    photos; ``run``: the run's record, kept in each case.json it makes; ``probe_sun``: each envmap
    shows the sun's disk (indoor and outdoor kinds); ``profile`` ``"wide"``: the test profile of
    :mod:`sunlit.bench.wide` (indoor and outdoor kinds). Returns the summary."""
    out = Path(out)
    if profile not in PROFILES:
        raise ParameterError(f"--profile must be one of {', '.join(PROFILES)}, got {profile!r}")
    if profile == "wide" and kind not in ("indoor", "outdoor", "outdoor-wild"):
        raise ParameterError(f"--profile wide: only indoor, outdoor and outdoor-wild cases have a wide profile, "
                             f"not --kind {kind}")
    if profile == "foliage" and kind != "multiview":
        raise ParameterError(f"--profile foliage: only multiview cases have a foliage profile, not --kind {kind}")
    if profile == "cluttered" and kind != "indoor":
        raise ParameterError(f"--profile cluttered: only indoor cases have a cluttered profile, not --kind {kind}")
    if profile == "receivers" and kind != "indoor":
        raise ParameterError(f"--profile receivers: only indoor cases have a receivers profile, not --kind {kind}")
    if cases < 1:
        raise ParameterError(f"--cases must be at least 1, got {cases}")
    if res < 32:
        raise ParameterError(f"--res must be at least 32, got {res}")
    if kind not in ("indoor", "outdoor", "outdoor-wild", "multiview"):
        raise ParameterError(f"--kind must be indoor, outdoor, outdoor-wild or multiview, got {kind!r}")
    if probe_sun and kind not in ("indoor", "outdoor", "outdoor-wild"):
        raise ParameterError(f"--probe-sun: only indoor and outdoor cases have an envmap to draw the sun in, "
                             f"not {kind}")
    if meshes_dir is not None and not Path(meshes_dir).is_dir():
        raise ParameterError(f"--meshes {meshes_dir}: not a folder")
    if out.exists() and not out.is_dir():
        raise ParameterError(f"{out}: exists and is not a folder")
    with kept_once_a_case_is_made(out, out / "objects") as case_made:   # nothing made: nothing left
        return _make_all(out, cases, seed, kind, res, samples, meshes_dir, progress, case_made, probe_sun,
                         profile, views, run)


def _make_all(out, cases, seed, kind, res, samples, meshes_dir, progress, case_made,
              probe_sun=False, profile="dev", views=12, run=None) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    from tqdm import tqdm
    if kind == "multiview":
        return _make_multiview(out, cases, seed, res, samples, progress, case_made, views, profile, run)
    objects = prepare_objects(out, meshes_dir)
    failed_checks = []

    def one(i, case_dir):
        checks = make_case(case_dir, i, seed, kind, res, samples, objects, probe_sun, profile, run)
        if not (checks["I_eq_AS_ok"] and checks["shading_split_ok"]):
            failed_checks.append(case_dir.name)
            log.warning("%s fails an identity check: %s", case_dir.name, json.dumps(checks))
    made, kept = make_cases(out, cases, "case.json", one,
                            lambda it: tqdm(it, desc="bench make", unit="case", disable=not progress), case_made)
    return {"folder": str(out), "made": made, "kept": kept, "identity_check_failures": failed_checks}


def _make_multiview(out, cases, seed, res, samples, progress, case_made, views: int = 12,
                    profile: str = "dev", run: dict | None = None) -> dict:
    """``--kind multiview`` (:mod:`sunlit.bench.multiview`): ``views`` photos per case and their layers;
    ``profile`` "foliage": with the casters the proxy lacks (:mod:`sunlit.bench.casters`)."""
    from tqdm import tqdm

    from sunlit.bench.multiview import make_multiview_case
    failed = []

    def one(i, case_dir):
        bar = tqdm(total=views, desc=f"bench make {case_dir.name}", unit="view", disable=not progress)
        try:
            checks = make_multiview_case(case_dir, i, seed, res, samples, views, progress=bar.update, profile=profile,
                                         run=run)
        finally:
            bar.close()
        if not checks["indirect_ok"]:
            failed.append(case_dir.name)
            log.warning("%s fails the layer check: %s", case_dir.name, json.dumps(checks))
    made, kept = make_cases(out, cases, "case.json", one, made_one=case_made)
    return {"folder": str(out), "made": made, "kept": kept, "identity_check_failures": failed}
