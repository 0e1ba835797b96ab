"""Up, floor and free table tops of a scan (dataset generator)."""
import numpy as np
import pytest

from sunlit.errors import ParameterError
from sunlit.geometry.support import drop_candidates, rotation_to_z, scan_up, support_surfaces


def test_rotation_to_z():
    for u in ([0, 0, 1.0], [0, 0, -1.0], [0.3, -0.8, 0.2], [0, -1.0, 0]):
        u = np.asarray(u) / np.linalg.norm(u)
        R = rotation_to_z(u)
        assert np.allclose(R @ u, [0, 0, 1], atol=1e-12)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1)


def _room_with_table():
    from sunlit.bench.scans import _merge, grid_box
    room = grid_box((0, 0, 1.3), (4, 5, 2.6), 0.1)
    table = grid_box((0.8, 1.0, 0.72), (0.8, 0.6, 0.04), 0.05)
    return _merge([room, table])


def test_up_floor_and_tables_of_a_tilted_scan():
    pytest.importorskip("open3d")
    from sunlit.bench.scans import pose_looking
    from sunlit.geometry.raycast import MeshRaycaster
    V, F = _room_with_table()
    tilt = np.array([[1, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]])
    Vt = V @ tilt.T
    # cameras with their up axis about +z of the room (pose_looking's world is y down: map it)
    to_room = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]])         # y-down world -> z-up room
    poses = []
    for k in range(8):
        M = pose_looking(0.7 * k, 0.1 * np.sin(k), [0, -1.5, 0])
        M2 = np.eye(4)
        M2[:3, :3] = M[:3, :3] @ to_room.T @ tilt.T
        M2[:3, 3] = -M2[:3, :3] @ (tilt @ np.array([0.0, 0.0, 1.5]))
        poses.append(M2)
    up = scan_up(Vt, F, poses)
    assert np.degrees(np.arccos(up @ (tilt @ [0, 0, 1.0]))) < 0.01       # snapped to the floor's normal
    rc = MeshRaycaster(Vt, F)
    assert 0.70 in np.round(support_surfaces(Vt, F, up).heights, 2)   # without rays: the underside too
    s = support_surfaces(Vt, F, up, rc)
    assert s.floor == pytest.approx(0.0, abs=0.011)
    table_h = np.unique(np.round(s.heights[s.kind == "table"], 2))
    assert table_h.tolist() == [0.74]
    rng = np.random.default_rng(0)
    pts = drop_candidates(rc, Vt, F, s, up, 500, rng)
    local = pts @ tilt                                            # back in the room's frame
    under = (np.abs(local[:, 0] - 0.8) < 0.4) & (np.abs(local[:, 1] - 1.0) < 0.3) & (local[:, 2] < 0.5)
    assert len(pts) > 100 and not under.any()                     # nothing under the table
    near_wall = (np.abs(local[:, 0]) > 2 - 0.1) | (np.abs(local[:, 1]) > 2.5 - 0.1)
    assert not near_wall.any()                                    # the footprint is clear of the walls
    on_table = np.abs(local[:, 2] - 0.74) < 0.01
    assert on_table.any() and np.all(np.abs(local[on_table, 0] - 0.8) < 0.4 - 0.1 + 1e-6)


def test_no_floor_is_a_clear_error():
    from sunlit.bench.scans import grid_box
    V, F = grid_box((0, 0, 1), (2, 0.02, 2), 0.1)                    # one thin wall: its top is tiny
    V = V[:, [0, 2, 1]]                                             # stand it up: level faces are its edges
    F = F[:, ::-1]
    with pytest.raises(ParameterError, match="no floor"):
        support_surfaces(V @ np.diag([1, 1, 1]), F, [0, 1.0, 0.0])
