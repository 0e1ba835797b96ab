"""Description of a synthetic sunlit scene with known ground truth (no Blender).

Used by ``sunlit demo`` (and the benchmark generator) to make scene folders
whose every map is exact: a textured Lambertian floor, Lambertian boxes
(walls, pergola bars, furniture) that cast sun shadows, a SUN lamp and a
uniform or gradient sky. Coordinates are a room frame with +Z up; the camera
pose turns them into SPEC camera space.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Box:
    center: tuple
    size: tuple                  # full extents along room x, y, z
    albedo: tuple = (0.6, 0.6, 0.6)


@dataclass
class SyntheticScene:
    width: int = 320
    height: int = 240
    fov_deg: float = 60.0                    # horizontal
    camera_position: tuple = (0.0, -3.0, 1.6)
    camera_pitch_deg: float = -25.0          # negative looks down
    camera_yaw_deg: float = 0.0              # about +Z, 0 looks along +Y
    floor_albedo: tuple = (0.55, 0.42, 0.30)
    floor_albedo2: tuple = (0.30, 0.22, 0.16)   # second checker colour
    floor_checker_size: float = 0.5
    floor_texture: str = "tiles"             # "tiles" (checker), "wood" (bands), "plain"
    boxes: list = field(default_factory=list)
    lamps: list = field(default_factory=list)    # [(position_room, power_w, colour)]
    portals: list = field(default_factory=list)  # [(centre_room, size_xy, normal_room)] window portals
    sun_dir_room: tuple | None = None        # overrides elevation/azimuth when given
    sun_elevation_deg: float = 45.0
    sun_azimuth_deg: float = 200.0           # from +X towards +Y
    sun_irradiance: float = 3.0
    sun_color: tuple = (1.0, 1.0, 1.0)       # multiplies sun_irradiance per channel
    sun_angle_deg: float = 0.53
    sky_color: tuple = (0.25, 0.35, 0.55)    # radiance, upper hemisphere
    ground_color: tuple = (0.05, 0.05, 0.05) # radiance below the horizon
    sky_model: str = "gradient"              # "gradient" (sky_color) or "perez" (outdoor paper Eq. 7)
    sky_turbidity: float = 2.5               # Perez sky: Preetham turbidity
    sky_zenith: tuple = (0.08, 0.1, 0.14)    # Perez sky: zenith radiance L_z^sky (RGB)
    insert_point: tuple = (0.0, 1.0, 0.0)    # room frame, on the floor
    envmap_height: float = 0.15              # envmap probe above the floor
    samples: int = 64
    seed: int = 0

    def world_to_camera(self) -> np.ndarray:
        """4x4 room -> OpenCV camera (x right, y down, z forward)."""
        p, y = np.deg2rad(self.camera_pitch_deg), np.deg2rad(self.camera_yaw_deg)
        f = np.array([-np.sin(y) * np.cos(p), np.cos(y) * np.cos(p), np.sin(p)])
        r = np.array([np.cos(y), np.sin(y), 0.0])
        d = np.cross(f, r)
        R = np.stack([r, d, f], axis=0)
        M = np.eye(4)
        M[:3, :3] = R
        M[:3, 3] = -R @ np.asarray(self.camera_position, dtype=np.float64)
        return M

    def sun_direction_room(self) -> np.ndarray:
        if self.sun_dir_room is not None:
            d = np.asarray(self.sun_dir_room, dtype=np.float64)
            return d / np.linalg.norm(d)
        e, a = np.deg2rad(self.sun_elevation_deg), np.deg2rad(self.sun_azimuth_deg)
        return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])

    def sun_irradiance_rgb(self) -> np.ndarray:
        return float(self.sun_irradiance) * np.asarray(self.sun_color, dtype=np.float64)

    def up_cam(self) -> np.ndarray:
        """The room's +Z (the ground normal) in camera space."""
        return self.world_to_camera()[:3, :3] @ np.array([0.0, 0.0, 1.0])

    def perez_sky_envmap(self, width: int = 512) -> np.ndarray:
        """The Perez sky (camera space, SPEC equirect) above the horizon and
        ``ground_color`` below it: the world of a ``sky_model="perez"`` scene."""
        from sunlit.lighting.envmap import equirect_directions
        from sunlit.lighting.sky import sky_envmap
        env = sky_envmap(self.sun_direction_cam(), self.up_cam(), self.sky_zenith,
                         turbidity=self.sky_turbidity, width=width)
        below = equirect_directions(width, width // 2) @ self.up_cam() <= 0
        env[below] = np.asarray(self.ground_color, np.float32)
        return env

    def sun_direction_cam(self) -> np.ndarray:
        return self.world_to_camera()[:3, :3] @ self.sun_direction_room()

    def camera(self):
        """The pinhole camera (SPEC intrinsics) of the photo."""
        from sunlit.geometry.camera import Camera, K_from_fov
        return Camera(K=K_from_fov(self.width, self.height, self.fov_deg),
                      width=self.width, height=self.height)

    def floor_point_room(self, col, row):
        """Room-frame point of the floor (z = 0) seen at pixel centre (col, row),
        or None if that ray does not go down to the floor."""
        M = self.world_to_camera()
        ray = M[:3, :3].T @ self.camera().rays(np.array([[col + 0.5, row + 0.5]]))[0]
        if ray[2] > -1e-3:
            return None
        c = np.asarray(self.camera_position, dtype=np.float64)
        return c + ray * (-c[2] / ray[2])

    def to_cam(self, p) -> np.ndarray:
        M = self.world_to_camera()
        return M[:3, :3] @ np.asarray(p, dtype=np.float64) + M[:3, 3]


def demo_scene(width=320, height=240, samples=32) -> SyntheticScene:
    """A sunlit courtyard: a pergola of bars casts stripes across the spot
    where the demo puts its object, next to a wall and a low bench."""
    bars = [Box(center=(0.0, -0.6 + 0.45 * i, 2.2), size=(4.0, 0.16, 0.12), albedo=(0.5, 0.45, 0.4))
            for i in range(6)]
    posts = [Box(center=(x, 0.5, 1.1), size=(0.12, 0.12, 2.2), albedo=(0.5, 0.45, 0.4))
             for x in (-1.9, 1.9)]
    wall = Box(center=(0.0, 4.0, 1.5), size=(8.0, 0.2, 3.0), albedo=(0.7, 0.68, 0.62))
    bench = Box(center=(-1.2, 1.6, 0.225), size=(0.9, 0.4, 0.45), albedo=(0.35, 0.4, 0.5))
    return SyntheticScene(width=width, height=height, boxes=bars + posts + [wall, bench],
                          camera_position=(0.0, -1.3, 1.5), camera_pitch_deg=-38.0,
                          sun_elevation_deg=55.0, sun_azimuth_deg=250.0,
                          insert_point=(0.1, 1.0, 0.0), samples=samples)
