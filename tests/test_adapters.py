"""Optional learned adapters: never downloaded, a clear one-line error when the
file or PyTorch is missing, and the depth-to-normal step they share."""
import importlib.util

import numpy as np
import pytest

from sunlit.adapters import normals_from_depth, require_torch
from sunlit.cli import main
from sunlit.data import bundled_mesh
from sunlit.errors import InputFileError, MissingDependencyError
from sunlit.geometry.camera import Camera, K_from_fov
from sunlit.io.images import write_image

BUNNY = bundled_mesh()


def test_normals_of_a_tilted_plane():
    cam = Camera(K=K_from_fov(64, 48, 60), width=64, height=48)
    n_true = np.array([0.2, -0.9, -0.3])
    n_true /= np.linalg.norm(n_true)
    rays = cam.pixel_rays()                      # z = 1 per pixel
    t = -2.0 / (rays @ n_true)                   # plane n . X = -2 (in front, facing the camera)
    depth = np.where(t > 0, t * rays[..., 2], 0).astype(np.float32)
    n = normals_from_depth(cam, depth)
    ok = np.linalg.norm(n, axis=2) > 0
    assert ok.mean() > 0.3 and not ok[depth == 0].any()
    assert np.allclose(n[ok], n_true, atol=1e-4)


def test_missing_weights_file(tmp_path):
    with pytest.raises(InputFileError, match="nothing is downloaded"):
        require_torch("--depth-model", tmp_path / "none.pt")


@pytest.mark.skipif(importlib.util.find_spec("torch") is not None, reason="torch is installed")
def test_missing_torch_is_one_line_through_the_cli(tmp_path, capsys):
    weights = tmp_path / "moge.pt"
    weights.write_bytes(b"not really")
    photo = tmp_path / "p.png"
    write_image(photo, np.full((48, 64, 3), 0.3, np.float32))
    out = tmp_path / "o.png"
    code = main(["insert", str(photo), "--object", str(BUNNY), "--at", "30,40", "--height", "0.3",
                 "--fov", "60", "--depth-model", str(weights), "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.startswith("sunlit: error:")]
    assert len(lines) == 1 and "pip install torch" in lines[0]
    assert not out.exists()
    with pytest.raises(MissingDependencyError):
        require_torch("--intrinsics-model", weights)
