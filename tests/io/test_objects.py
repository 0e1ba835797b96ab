"""The one mesh reader (trimesh, :func:`sunlit.io.objects.read_mesh_arrays`): quads and n-gons
triangulated with every vertex kept in the file's order, a PLY's own normals, STL's facet corners
merged. Expected values come from the files' text, not from a mesh library."""
import struct

import numpy as np
import pytest

from sunlit.io.objects import read_mesh_arrays

PLY_HEAD = ("ply\nformat {fmt} 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "property float nx\nproperty float ny\nproperty float nz\nelement face 1\n"
            "property list uchar int vertex_indices\nend_header\n")


def test_a_ply_keeps_its_own_normals_ascii_and_binary(tmp_path):
    rows = [(0, 0, 0, 0, 0.6, 0.8), (1, 0, 0, 0, 0.6, 0.8), (0, 1, 0, 0, 0.6, 0.8)]   # not the face's (0, 0, 1)
    a = tmp_path / "a.ply"
    a.write_text(PLY_HEAD.format(fmt="ascii") + "".join(" ".join(map(str, r)) + "\n" for r in rows) + "3 0 1 2\n")
    b = tmp_path / "b.ply"
    b.write_bytes(PLY_HEAD.format(fmt="binary_little_endian").encode() + b"".join(struct.pack("<6f", *r) for r in rows)
                  + struct.pack("<B3i", 3, 0, 1, 2))
    for p in (a, b):
        V, F, N = read_mesh_arrays(p, normals=True)
        assert V.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]] and F.tolist() == [[0, 1, 2]]
        assert np.allclose(N, [[0, 0.6, 0.8]] * 3, atol=1e-6)


def test_without_normals_they_are_the_area_weighted_face_normals(tmp_path):
    # two triangles folded along the x axis: areas 1 (in z = 0, normal +z) and 2 (normal -y after the fold)
    p = tmp_path / "fold.obj"
    p.write_text("v 0 0 0\nv 2 0 0\nv 0 1 0\nv 0 0 2\nf 1 2 3\nf 1 4 2\n")
    V, F, N = read_mesh_arrays(p, normals=True)
    assert F.tolist() == [[0, 1, 2], [0, 3, 1]]
    # vertex 0 and 1 are in both: (0, 0, 2) + (0, 4, 0) (the faces' cross products), normalised
    assert np.allclose(N[0], np.array([0, 4, 2]) / np.hypot(4, 2)) and np.allclose(N[1], N[0])
    assert np.allclose(N[2], [0, 0, 1]) and np.allclose(N[3], [0, 1, 0])


def test_quads_and_an_ngon_with_texture_coordinates_keep_every_vertex_in_order(tmp_path):
    text = ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 1.5 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 1 1\n"
            "f 1/1 2/2 3/3 5/1 4/2\nf 1/3 2/1 6/2\nf 2 3 6\n")
    p = tmp_path / "house.obj"
    p.write_text(text)
    V, F = read_mesh_arrays(p)
    assert V.tolist() == [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 1.5, 0], [0, 0, 1]]
    assert len(F) == (5 - 2) + 1 + 1
    tris = {frozenset(f) for f in F.tolist()}
    assert {frozenset((0, 1, 5)), frozenset((1, 2, 5))} <= tris                # the two triangles as written
    assert all(max(f) <= 4 for f in tris - {frozenset((0, 1, 5)), frozenset((1, 2, 5))})   # the pentagon's


def test_an_stl_is_a_connected_mesh(tmp_path):
    # a tetrahedron as ASCII STL: 4 facets of 3 corners each, 4 distinct points
    P = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    tris = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    body = "".join("facet normal 0 0 0\n outer loop\n" + "".join(f"  vertex {' '.join(map(str, P[i]))}\n" for i in t)
                   + " endloop\nendfacet\n" for t in tris)
    p = tmp_path / "tet.stl"
    p.write_text("solid tet\n" + body + "endsolid tet\n")
    V, F = read_mesh_arrays(p)
    assert len(V) == 4 and len(F) == 4 and sorted(map(tuple, V.tolist())) == sorted(P)


@pytest.mark.parametrize("text", ["", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"], ids=["empty", "points"])
def test_no_faces_is_one_message(tmp_path, text):
    from sunlit.errors import InputFileError
    p = tmp_path / "x.obj"
    p.write_text(text)
    with pytest.raises(InputFileError, match="x.obj: has no faces"):
        read_mesh_arrays(p)
