"""Rich intrinsic images from several photos (multi-view paper): reflectance,
sun, sky and indirect layers of the chosen views.

The method as a sequence of named steps (:func:`decompose_views`):

1. ``reconstruct_step``   §4.2: COLMAP structure from motion on the photos
                          (:mod:`sunlit.estimation.reconstruction`), or ``--colmap``;
                          the world's up from the cameras and the metric scale from
                          the eye-level prior (the cameras' median height above the
                          ground, the points' 5th height percentile, is 1.6 m:
                          :data:`sunlit.geometry.scale.CAMERA_HEIGHT_PRIOR`);
2. ``geometry_step``      §4.2: PCA normals (Hoppe), the Poisson proxy
                          (:mod:`sunlit.geometry.pointcloud`);
3. the light           the appendix: the probe (SPEC equirect in the camera
                          space of the reference view; the sun's disk it shows taken
                          out, :mod:`sunlit.estimation.probe_sun`, its direction and
                          unclipped irradiance the sun's unless given) and the sun's
                          direction turned into the world (:func:`run_method`) - or,
                          without a probe, ``sky_step``:
                          a Perez sky fitted to the sky the views see
                          (:mod:`sunlit.lighting.multiview.sky`); ``sun_step``:
                          the sun's direction, when not given, from the views'
                          shadows and the proxy (:mod:`sunlit.lighting.sun.multiview`);
                          the sun's irradiance given, from ``--gray-card`` (appendix Eqs. 21-22; the views'
                          exposures and the default white balance too: :mod:`sunlit.lighting.multiview.colour`)
                          or from the ground points in sun and shadow (``sun_irradiance_from_points``);
4. the illumination      §5 at the points
                          (:mod:`sunlit.lighting.multiview.illumination`);
5. ``visibility_step``    §6: the sun visibility refined from the proxy's shadow rays
                          by mean-shift on the candidate reflectance curves
                          (:mod:`sunlit.lighting.multiview.visibility`);
6. ``layers_for_view``    §7 per view (:mod:`sunlit.lighting.multiview.layers`);
7. outputs per view: the four layers, a SPEC scene folder (depth and normals
   from the proxy, ``camera.json`` with ``world_to_camera``), a contact sheet; ``points.ply``,
   ``proxy.ply`` (binary), ``sparse/0/`` (the COLMAP model, binary), ``record.json``.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sunlit.errors import InputFileError, ParameterError
from sunlit.lighting.multiview.layers import MAX_SOLVE_PIXELS, layers_for_view
from sunlit.options import IntrinsicsRequest


def _read(path):
    from sunlit.io.images import read_image
    return read_image(path)


def reconstruct_step(req: IntrinsicsRequest):
    """§4.2: the registered views and points, metric by the eye-level prior."""
    from sunlit.estimation.reconstruction import densify, photo_paths, read_colmap, structure_from_motion
    from sunlit.geometry.pointcloud import up_from_cameras
    from sunlit.geometry.scale import CAMERA_HEIGHT_PRIOR
    from sunlit.validate import check_path
    paths = [check_path("photo", p) for p in photo_paths(req.photos)]      # names COLMAP and OpenCV can open
    rec = read_colmap(req.colmap, paths, _read) if req.colmap else structure_from_motion(
        paths, _read, max_size=req.max_size, threads=req.sfm_threads)
    up = up_from_cameras([v.world_to_camera for v in rec.views])
    ground = float(np.percentile(rec.points @ up, 5))
    heights = np.array([v.centre @ up for v in rec.views]) - ground
    h = float(np.median(heights))
    if not h > 0:
        raise InputFileError("the cameras are not above the reconstructed ground; the photos need a view of it")
    return densify(rec.scaled(CAMERA_HEIGHT_PRIOR[0] / h)), up


def geometry_step(rec):
    """§4.2: oriented normals of the points that keep one, the proxy (vertices, faces), and every point's
    visibility by a depth test against it (in place)."""
    from sunlit.estimation.reconstruction import update_visibility
    from sunlit.geometry.pointcloud import orient_normals, pca_normals, proxy_mesh
    normals, keep = pca_normals(rec.points)
    normals = orient_normals(rec.points, normals, rec.visibility, np.array([v.centre for v in rec.views]))
    V, F = proxy_mesh(rec.points[keep], normals[keep])
    rec.visibility = update_visibility(rec, V, F)
    return normals, keep, V, F


def sun_step(rec, V, F, up, I_pts, normals, keep):
    """The sun's direction (world) from the views' shadows and the proxy when it is not given
    (:func:`sunlit.lighting.sun.multiview.sun_from_shadows`)."""
    from sunlit.lighting.sun.multiview import sun_from_shadows
    return sun_from_shadows(rec.points[keep], normals[keep], I_pts[keep], V, F, up)


def sky_step(rec, V, F, up, I_pts, normals, keep, sun_world=None):
    """The appendix without a probe: the Perez sky of the views' sky pixels (world frame), the distant
    ground below the horizon as the median radiance of the ground points (normal within 25 degrees of
    up); also the sun's direction when ``sun_world`` is None. Returns a :class:`SkyFit`."""
    from sunlit.geometry.raycast import MeshRaycaster
    from sunlit.lighting.multiview.sky import fit_sky, sky_samples
    ldr = all(Path(v.name).suffix.lower() != ".exr" for v in rec.views)
    dirs, rgb, _ = sky_samples(rec.views, MeshRaycaster(V, F), up, ldr=ldr)
    ground = keep & (normals @ up > np.cos(np.radians(25)))
    g = np.median(I_pts[ground], axis=0) if ground.sum() >= 20 else np.median(I_pts[keep], axis=0)
    return fit_sky(dirs, rgb, up, g, sun_dir=sun_world)


def visibility_step(I_pts, illum, normals, keep):
    """§6: the sun visibility at the points by mean-shift on their candidate reflectance curves
    (:mod:`sunlit.lighting.multiview.visibility`), from the proxy's shadow rays."""
    from sunlit.lighting.multiview.visibility import sun_visibility
    return sun_visibility(I_pts, illum.sun_hat, illum.sky, illum.indirect, normals, illum.v_sun_init, usable=keep)


@dataclass
class MethodState:
    """What the steps found (for the outputs and the benchmark's baselines)."""

    rec: object
    up: np.ndarray
    normals: np.ndarray
    keep: np.ndarray
    proxy: tuple                  # (vertices, faces)
    vertex_radiance: np.ndarray
    env_world: np.ndarray
    sun_world: np.ndarray
    sun_irradiance: np.ndarray
    illum: object
    ref: object
    results: dict                 # view name -> (view, layers, depth, normal, constrained pixels)
    visibility: object = None     # SunVisibility of §6 (None: the proxy's shadow rays)
    sky: object = None            # SkyFit when the sky came from the photos
    sun_estimate: object = None   # SunFromShadows when the sun's direction was not given
    probe_sun: object = None      # ProbeSun: the sun the probe showed, taken out of it
    colour: dict = None           # the exposures, the gray card and the white balance, as recorded


def run_method(req: IntrinsicsRequest, env_cam, stage=lambda name: None) -> MethodState:
    """Steps 1-6 (no files written)."""
    from sunlit.estimation.reconstruction import photo_paths
    from sunlit.geometry.directions import unit_vector
    from sunlit.geometry.pointcloud import dominant_planes, proxy_depth_normal, smooth_vertex_normals
    from sunlit.lighting.envmap.equirect import rotate_envmap
    from sunlit.lighting.multiview.colour import (
        calibrate_with_card,
        check_card_views,
        normalise_exposures,
        white_balance,
    )
    from sunlit.lighting.multiview.illumination import (
        illumination_at_points,
        point_radiance,
        sun_irradiance_from_points,
    )
    probe = None
    if env_cam is not None:       # the probe's sun out of the sky term: the sun is l_world and E
        from sunlit.estimation.probe_sun import probe_sun
        env_cam, probe = probe_sun(env_cam, req.sun_dir, f"--envmap {req.envmap}")
    rec, up = reconstruct_step(req)
    stage("reconstruction")
    names = [v.name for v in rec.views]
    chosen = list(req.views) if req.views else names
    for n in chosen:
        rec.view(n)                                   # raises naming the registered views
    if req.gray_card is not None:                     # a card the capture cannot use: said before the minutes
        check_card_views({v.name: v for v in rec.views}, req.gray_card)
    ref = rec.views[rec.view(req.reference_view or sorted(Path(p).name for p in photo_paths(req.photos))[0])]
    normals, keep, V, F = geometry_step(rec)
    colour = {"exposure": normalise_exposures(rec, ref).record}       # the views at the reference's exposure
    stage("geometry")
    R0 = ref.world_to_camera[:3, :3]
    I_pts = point_radiance(rec.points, rec.visibility, rec.views)
    l_world = None if req.sun_dir is None else R0.T @ unit_vector(req.sun_dir, "--sun-dir")
    if l_world is None and probe is not None and probe.direction is not None:
        l_world = R0.T @ probe.direction
    if l_world is not None and l_world @ up <= 0:
        raise ParameterError("--sun-dir is below the horizon of the reconstructed scene (the cameras' up); "
                             "give the direction towards the sun, in the reference view's camera space")
    sun_est = None
    if l_world is None:
        sun_est = sun_step(rec, V, F, up, I_pts, normals, keep)
        l_world = sun_est.direction
    sky = None
    if env_cam is None:
        sky = sky_step(rec, V, F, up, I_pts, normals, keep, sun_world=l_world)
    env_world = rotate_envmap(env_cam, R0.T) if env_cam is not None else sky.envmap   # out(d_w) = env(R0 d_w)
    from scipy.spatial import cKDTree
    vrad = I_pts[keep][cKDTree(rec.points[keep]).query(V)[1]]
    E_given = req.sun_irradiance if req.sun_irradiance is not None else (
        None if probe is None else probe.irradiance)
    if req.gray_card is not None:                 # appendix Eqs. 21-22: the environment's K, the sun's E
        env_world, E_given, colour["gray_card"] = calibrate_with_card(
            rec.views, req.gray_card, req.card_reflectance, V, F, vrad, env_world, up, l_world, req.rays)
    E = np.ones(3) if E_given is None else np.broadcast_to(np.asarray(E_given, np.float64), (3,)).copy()
    illum = illumination_at_points(rec.points, normals, V, F, vrad, env_world, up, l_world, E, n_rays=req.rays)
    if E_given is None:
        E = sun_irradiance_from_points(I_pts, illum, keep, normals, up, l_world)
        illum.sun_hat = illum.sun_hat * E[None]       # it was computed for E = 1
    stage("illumination")
    sv = visibility_step(I_pts, illum, normals, keep) if req.refine_visibility else None
    v_sun = illum.v_sun_init if sv is None else sv.v_sun
    used = keep if sv is None else keep & sv.used
    E, env_world, colour["white_balance"] = white_balance(req.white_balance_mode, illum, v_sun, normals, used, up,
                                                          l_world, E, env_world)
    sun_pts = v_sun[:, None] * illum.sun_hat
    S_pts = sun_pts + illum.sky + illum.indirect
    stage("visibility")
    results = {}
    vn = smooth_vertex_normals(V, F)
    planes = dominant_planes(rec.points[keep])
    for n in chosen:
        view = rec.views[rec.view(n)]
        layers, n_px = layers_for_view(view, rec, S_pts, sun_pts, illum.sky, illum.indirect, used, normals=normals,
                                       v_pts=v_sun, sun_hat_pts=illum.sun_hat)
        layers["photo"] = view.image
        depth, nrm = proxy_depth_normal(view, V, F, vn, planes)
        results[n] = (view, layers, depth, nrm, n_px)
    stage("propagation")
    return MethodState(rec, up, normals, keep, (V, F), vrad, env_world, l_world, E, illum, ref, results, sv, sky,
                       sun_est, probe, colour)


def decompose_views(req: IntrinsicsRequest) -> dict:
    """Steps 1-7; the output folder is written complete or not at all. Returns the record."""
    from tqdm import tqdm

    from sunlit.io.images import write_exr, write_sheet
    from sunlit.io.outputs import check_output_folder, write_folder_atomically
    from sunlit.io.run_record import run_record
    from sunlit.io.scene_folder import SceneFolder, write_scene_folder
    from sunlit.lighting.envmap.equirect import rotate_envmap
    out = Path(req.output)
    check_output_folder(out, inputs=[req.envmap] if req.envmap is not None else [], input_folders=[req.photos])
    env_cam = None if req.envmap is None else _read(req.envmap)
    if env_cam is not None and env_cam.shape[1] != 2 * env_cam.shape[0]:
        raise InputFileError(f"--envmap {req.envmap}: {env_cam.shape[1]} x {env_cam.shape[0]} pixels is not an "
                             "equirectangular environment map (2:1)")
    t, bar = {}, tqdm(total=6, desc="intrinsics", unit="step", disable=not req.progress)

    def stage(name):
        t[name] = time.perf_counter() - t0_[0]
        t0_[0] = time.perf_counter()
        bar.set_postfix_str(name)
        bar.update(1)
    t0_ = [time.perf_counter()]
    try:
        st = run_method(req, env_cam, stage)
    except BaseException:
        bar.close()                  # its last state before the error line, not after it
        raise
    rec, up, normals, keep, (V, F), E, ref, results, l_world, names = (
        st.rec, st.up, st.normals, st.keep, st.proxy, st.sun_irradiance, st.ref, st.results, st.sun_world,
        [v.name for v in st.rec.views])
    record = {"method": "rich-intrinsics", "registered": names, "unregistered": rec.unregistered,
              "points": int(len(rec.points)), "points_with_normals": int(keep.sum()),
              "proxy": {"vertices": int(len(V)), "faces": int(len(F))},
              "up_world": up.tolist(), "sun_direction_world": l_world.tolist(), "sun_irradiance": E.tolist(),
              "sun_irradiance_source": "--sun-irradiance" if req.sun_irradiance is not None
              else "the gray card in sun and shadow (appendix Eqs. 21-22)" if req.gray_card is not None
              else "the probe's sun disk" if st.probe_sun is not None and st.probe_sun.irradiance is not None
              else "ground points in sun and shadow",
              "sun_visibility": "proxy shadow rays" if st.visibility is None else {
                  "method": "section 6 mean-shift on candidate curves", "clusters": st.visibility.n_clusters,
                  "iterations": st.visibility.iterations, "points_used": int(st.visibility.used.sum())},
              "environment": "--envmap" if req.envmap is not None else "a Perez sky fitted to the photos' sky",
              "sun_direction_source": "--sun-dir" if req.sun_dir is not None else "the probe's sun disk"
              if st.sun_estimate is None else "the views' shadows and the proxy",
              **({"envmap_sun": st.probe_sun.record} if st.probe_sun is not None else {}), **st.colour,
              "reference_view": ref.name, "views": {}, "timings": t, "run": run_record(req)}
    if st.sun_estimate is not None:
        se = st.sun_estimate
        record["sun_from_shadows"] = {"z": se.score, "log_step": se.step, "points": se.points,
                                      "runner_up": {"degrees_away": se.runner_up_deg, "score": se.runner_up_score}}
    if st.sky is not None:
        record["sky_fit"] = {"turbidity": st.sky.turbidity, "zenith_radiance": st.sky.zenith_radiance.tolist(),
                             "relative_rms": st.sky.rel_rms, "sky_pixels": st.sky.pixels,
                             "ground_radiance": st.sky.ground.tolist()}

    def write(d):
        from dataclasses import replace

        from sunlit.estimation.reconstruction import write_colmap_model
        from sunlit.io.meshes import write_ply_points
        from sunlit.io.scan import write_ply_mesh
        write_ply_points(d / "points.ply", rec.points, rec.colors, normals)
        write_ply_mesh(d / "proxy.ply", V, F)
        write_colmap_model(rec, d / "sparse" / "0")          # COLMAP's GUI and --colmap read it
        for n, (view, layers, depth, nrm, n_px) in results.items():
            vd = d / Path(n).stem
            R = view.world_to_camera[:3, :3]
            cam = replace(view.camera, world_to_camera=view.world_to_camera)     # SPEC camera.json
            sf = SceneFolder(path=None, image=view.image, camera=cam, depth=depth, normal=nrm,
                             albedo=layers["reflectance"], shading=layers["total"], shading_sun=layers["sun"],
                             shading_env=layers["sky"] + layers["indirect"],
                             envmap=rotate_envmap(st.env_world, R).astype(np.float32),
                             lighting={"sun_direction": (R @ l_world).tolist(), "sun_irradiance": E.tolist()})
            write_scene_folder(vd, sf, image_format="exr")
            for k in ("reflectance", "sun", "sky", "indirect"):
                write_exr(vd / f"{k}.exr", layers[k])
            write_sheet(vd / "layers.png", [layers[k] for k in ("photo", "reflectance", "sun", "sky", "indirect")])
            record["views"][n] = {"folder": vd.name, "constrained_pixels": n_px,
                                  "points_seen": int(rec.visibility[:, rec.view(n)].sum())}
        (d / "record.json").write_text(json.dumps(record, indent=2))
    write_folder_atomically(out, write)
    stage("write")
    bar.close()
    return record


def edit_view(layers: Path, view: str, output: Path, mask: Path | None = None, albedo=None,
              sunset: float | None = None) -> dict:
    """`sunlit edit`: one view of a layers folder rebuilt with its material under ``mask`` given the
    colour ``albedo`` and / or the sun warmed by ``sunset`` (:mod:`sunlit.lighting.multiview.edits`); written
    to ``output`` (PNG / JPEG: sRGB, the photo's exposure; EXR: linear). The sunset leaves the pixels
    the proxy misses (the sky, the proxy's holes) as photographed. Returns what was done."""
    from sunlit.io.atomic import atomic_output
    from sunlit.io.files import json_field, optional_input, read_json
    from sunlit.io.images import read_mask, write_image
    from sunlit.io.outputs import check_output_path
    from sunlit.lighting.multiview import edits as edits
    layers = Path(layers)
    if mask is None and sunset is None:
        raise ParameterError("no edit asked for: give --recolour MASK.png --albedo R,G,B and / or --sunset AMOUNT")
    if (mask is None) != (albedo is None):
        raise ParameterError("--recolour MASK.png and --albedo R,G,B go together")
    rec_path = layers / "record.json"
    if optional_input(rec_path) is None:
        raise InputFileError(f"{layers}: not a layers folder of `sunlit intrinsics` (no record.json)")
    views = json_field(read_json(rec_path, "layers record"), "views", "object", str(rec_path))
    name = view if view in views else next((n for n in views if Path(n).stem == Path(view).stem), None)
    if name is None:
        raise ParameterError(f"--view {view}: not among the decomposed views ({', '.join(views)})")
    folder = json_field(views[name], "folder", "string", f"{rec_path} view {name}")
    if not folder or Path(folder).is_absolute() or ".." in Path(folder).parts:
        raise InputFileError(f"{rec_path} view {name}: 'folder' {folder!r} is not a folder inside {layers}")
    check_output_path(output, inputs=[mask] if mask else [], input_folders=[layers])
    d = layers / folder
    R, sun, sky, ind = (_read(d / f"{k}.exr") for k in ("reflectance", "sun", "sky", "indirect"))
    for k, a in (("sun", sun), ("sky", sky), ("indirect", ind)):
        if a.shape != R.shape:
            raise InputFileError(f"{d / f'{k}.exr'}: is {a.shape[1]}x{a.shape[0]}, reflectance.exr "
                                 f"{R.shape[1]}x{R.shape[0]}; the layers folder is damaged - decompose again")
    done = {"view": view}
    if mask is not None:
        R = edits.recolour(R, read_mask(mask), albedo)
        done["recolour"] = {"mask": str(mask), "albedo": list(albedo)}
    if sunset is not None:
        # where the proxy is missed (the sky, holes) the propagated sun layer is not light on a surface:
        # those pixels keep the photo's colour
        geo = _read(d / "depth.exr")[..., 0] > 0
        if geo.shape != R.shape[:2]:
            raise InputFileError(f"{d / 'depth.exr'}: is {geo.shape[1]}x{geo.shape[0]}, reflectance.exr "
                                 f"{R.shape[1]}x{R.shape[0]}; the layers folder is damaged - decompose again")
        sun = np.where(geo[..., None], edits.sunset(sun, sunset), sun)
        done["sunset"] = float(sunset)
    out = edits.compose(R, sun, sky, ind)
    with atomic_output(output) as tmp:
        write_image(tmp, out)
    return done


__all__ = ["MAX_SOLVE_PIXELS", "IntrinsicsRequest", "MethodState", "decompose_views", "edit_view", "geometry_step",
           "layers_for_view", "reconstruct_step", "run_method", "sky_step", "sun_step", "visibility_step"]
