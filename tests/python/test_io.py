"""PLY/OBJ I/O through the Python API: round trips in every format, bit-exact columns, errors."""

from __future__ import annotations

import os
import struct

import numpy as np
import pytest

import mend

FORMATS = ["ascii", "binary_little_endian", "binary_big_endian"]
BUNNY = "/usr/share/glmark2/models/bunny.obj"


def _rich_cloud(count: int = 50, seed: int = 7) -> mend.PointCloud:
    rng = np.random.default_rng(seed)
    quality = rng.random(count, dtype=np.float32)
    return mend.PointCloud(
        positions=rng.standard_normal((count, 3)).astype(np.float32),
        normals=rng.standard_normal((count, 3)).astype(np.float32),
        attributes={
            "red": rng.integers(0, 256, count, dtype=np.uint8),
            "label": rng.integers(-(2**31), 2**31 - 1, count, dtype=np.int32),
            "quality": quality,
            "confidence": rng.standard_normal(count),
            "s": rng.integers(-(2**15), 2**15 - 1, count, dtype=np.int16),
            "us": rng.integers(0, 2**16 - 1, count, dtype=np.uint16),
            "c": rng.integers(-128, 127, count, dtype=np.int8),
            "u": rng.integers(0, 2**32 - 1, count, dtype=np.uint32),
            "uv": rng.random((count, 2), dtype=np.float32),
        },
    )


def _double_coordinate_file(path, fmt: str, with_nan: bool) -> np.ndarray:
    """A hand-written PLY with double x/y/z, uchar colour, NaN payloads and faces."""
    count = 4
    xyz = np.array([[0.1, 0.2, 0.3], [1e-12, 1 + 1e-12, 2.5], [-7.25, 3.0, 1e10], [0.5, 0.25, 0.125]])
    quality_bits = [0x3F800000, 0x7FC01234 if with_nan else 0x40000000, 0xFF800001 if with_nan else 0, 0x3E800000]
    header = (
        "ply\nformat {} 1.0\ncomment hello\nobj_info made by hand\nelement vertex {}\n"
        "property double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty float quality\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
    ).format(fmt, count)
    if fmt == "ascii":
        rows = []
        for i in range(count):
            quality = struct.unpack("<f", struct.pack("<I", quality_bits[i]))[0]
            rows.append(f"{xyz[i, 0]!r} {xyz[i, 1]!r} {xyz[i, 2]!r} {200 + i} {quality!r}")
        body = ("\n".join(rows) + "\n3 0 1 2\n").encode()
    else:
        order = "<" if fmt == "binary_little_endian" else ">"
        body = b"".join(
            struct.pack(order + "dddBI", *xyz[i], 200 + i, quality_bits[i]) for i in range(count)
        ) + struct.pack(order + "Biii", 3, 0, 1, 2)
    with open(path, "wb") as file:
        file.write(header.encode() + body)
    return xyz


@pytest.mark.parametrize("fmt", FORMATS)
def test_round_trip_every_format_bit_for_bit(tmp_path, fmt):
    cloud = _rich_cloud()
    path = tmp_path / f"cloud_{fmt}.ply"
    mend.write_ply(path, cloud, format=fmt)
    back = mend.read_ply(path)
    assert len(back) == len(cloud)
    assert back.ply_format == fmt
    assert back.positions.dtype == np.float32 and back.positions.flags.c_contiguous
    assert back.positions.tobytes() == cloud.positions.tobytes()
    assert back.normals.tobytes() == cloud.normals.tobytes()
    for name, values in cloud.attributes.items():
        if values.ndim == 2:
            for c in range(values.shape[1]):
                assert back.attributes[f"{name}_{c}"].tobytes() == np.ascontiguousarray(values[:, c]).tobytes()
        else:
            assert back.attributes[name].dtype == values.dtype, name
            assert back.attributes[name].tobytes() == values.tobytes(), name

    # Writing what was read (no format given) keeps the format and every column.
    again = tmp_path / "again.ply"
    mend.write_ply(again, back)
    third = mend.read_ply(again)
    assert third.ply_format == fmt
    assert list(third.attributes) == list(back.attributes)
    for name in back.attributes:
        assert third.attributes[name].tobytes() == back.attributes[name].tobytes()


@pytest.mark.parametrize("fmt", FORMATS)
def test_double_coordinates_and_nan_payloads_survive(tmp_path, fmt):
    source = tmp_path / "source.ply"
    xyz = _double_coordinate_file(source, fmt, with_nan=fmt != "ascii")
    cloud = mend.read_ply(source)
    assert cloud.normals is None
    assert cloud.comments == ["hello"]
    np.testing.assert_array_equal(cloud.positions, xyz.astype(np.float32))
    assert cloud.attributes["x"].dtype == np.float64
    np.testing.assert_array_equal(np.stack([cloud.attributes[a] for a in "xyz"], axis=1), xyz)
    assert cloud.attributes["red"].tolist() == [200, 201, 202, 203]
    meta = cloud._ply
    assert meta.vertex_properties[0] == ("x", "double")
    assert meta.elements == [("vertex", 4), ("face", 1)]

    for out_fmt in FORMATS:
        out = tmp_path / f"out_{out_fmt}.ply"
        mend.write_ply(out, cloud, format=out_fmt)
        back = mend.read_ply(out)
        for name in ("x", "y", "z", "red"):
            assert back.attributes[name].tobytes() == cloud.attributes[name].tobytes(), (out_fmt, name)
        if out_fmt != "ascii":  # ascii text cannot carry NaN payloads
            assert back.attributes["quality"].tobytes() == cloud.attributes["quality"].tobytes()
        assert [p for p, _ in back._ply.vertex_properties] == ["x", "y", "z", "red", "quality"]
        assert back._ply.elements == [("vertex", 4), ("face", 1)]


def test_appended_points_and_new_columns(tmp_path):
    source = tmp_path / "source.ply"
    xyz = _double_coordinate_file(source, "binary_little_endian", with_nan=False)
    cloud = mend.read_ply(source)
    extra = np.array([[9.0, 8.0, 7.0]], dtype=np.float32)
    grown = mend.PointCloud(
        positions=np.vstack([cloud.positions, extra]),
        attributes={
            name: np.concatenate([values, np.zeros(1, values.dtype)]) for name, values in cloud.attributes.items()
        },
        _ply=cloud._ply,
    )
    grown.attributes["hole_id"] = np.arange(5, dtype=np.int32)
    out = tmp_path / "grown.ply"
    mend.write_ply(out, grown)
    back = mend.read_ply(out)
    assert len(back) == 5
    np.testing.assert_array_equal(back.attributes["x"][:4], xyz[:, 0])
    assert back.attributes["z"][4] == 7.0  # the new row comes from the float32 positions
    assert back.attributes["hole_id"].tolist() == [0, 1, 2, 3, 4]
    assert [p for p, _ in back._ply.vertex_properties][-1] == "hole_id"


def test_normals_present_and_absent(tmp_path):
    positions = np.arange(12, dtype=np.float32).reshape(4, 3)
    path = tmp_path / "plain.ply"
    mend.write_ply(path, mend.PointCloud(positions=positions))
    plain = mend.read_ply(path)
    assert plain.normals is None
    assert plain.attributes == {}
    assert plain.ply_format == "binary_little_endian"
    normals = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
    mend.write_ply(path, mend.PointCloud(positions=positions, normals=normals), format="ascii")
    oriented = mend.read_ply(path)
    np.testing.assert_array_equal(oriented.normals, normals)
    # Positions given as float64 / Fortran order are converted on construction.
    converted = mend.PointCloud(positions=np.asfortranarray(positions.astype(np.float64)))
    assert converted.positions.dtype == np.float32 and converted.positions.flags.c_contiguous


def test_keep_other_elements_false_drops_faces(tmp_path):
    source = tmp_path / "source.ply"
    _double_coordinate_file(source, "binary_big_endian", with_nan=False)
    cloud = mend.read_ply(source, keep_other_elements=False)
    assert cloud._ply.elements == [("vertex", 4)]


def test_missing_file_and_garbage(tmp_path):
    with pytest.raises(FileNotFoundError):
        mend.read_ply(tmp_path / "nope.ply")
    garbage = tmp_path / "garbage.ply"
    garbage.write_bytes(os.urandom(200))
    with pytest.raises(mend.InputError, match="not a PLY file"):
        mend.read_ply(garbage)
    assert issubclass(mend.InputError, ValueError)

    truncated = tmp_path / "truncated.ply"
    source = tmp_path / "source.ply"
    _double_coordinate_file(source, "binary_little_endian", with_nan=False)
    truncated.write_bytes(source.read_bytes()[:-30])
    with pytest.raises(ValueError, match=r"element 'vertex', row 3"):
        mend.read_ply(truncated)

    bad_ascii = tmp_path / "bad.ply"
    bad_ascii.write_text(
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
        "end_header\n0 0 0\n1 oops 1\n"
    )
    with pytest.raises(mend.InputError, match=r"row 1, property 'y', line 9"):
        mend.read_ply(bad_ascii)


def test_write_errors(tmp_path):
    cloud = mend.PointCloud(positions=np.zeros((3, 3), np.float32))
    with pytest.raises(ValueError, match="format"):
        mend.write_ply(tmp_path / "x.ply", cloud, format="binary")
    # arrays where the cloud and its format belong (write_ply(path, positions, normals)): a short,
    # clear message, not the array printed or numpy's elementwise comparison
    with pytest.raises(TypeError, match="must be a mend.PointCloud.*got ndarray"):
        mend.write_ply(tmp_path / "x.ply", cloud.positions)
    with pytest.raises(ValueError, match="got ndarray$"):
        mend.write_ply(tmp_path / "x.ply", cloud, np.zeros((3, 3), np.float32))
    with pytest.raises(OSError):
        mend.write_ply(tmp_path / "no_such_dir" / "x.ply", cloud)
    cloud.attributes["big"] = np.zeros(3, np.int64)
    with pytest.raises(ValueError, match="int64"):
        mend.write_ply(tmp_path / "x.ply", cloud)
    cloud.attributes = {"short": np.zeros(2, np.float32)}
    with pytest.raises(ValueError, match="short"):
        mend.write_ply(tmp_path / "x.ply", cloud)
    cloud.attributes = {"flag": np.array([True, False, True])}
    mend.write_ply(tmp_path / "x.ply", cloud)
    assert mend.read_ply(tmp_path / "x.ply").attributes["flag"].dtype == np.uint8
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        mend.PointCloud(positions=np.zeros((3, 2)))


@pytest.mark.skipif(not os.path.exists(BUNNY), reason="glmark2 bunny not installed")
def test_read_obj_bunny():
    cloud, triangles = mend.read_obj(BUNNY)
    assert len(cloud) == 34835
    assert triangles.shape == (69666, 3) and triangles.dtype == np.int32
    assert triangles.max() < len(cloud)
    assert cloud.normals is None


def test_read_obj_errors(tmp_path):
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nf 1 2 3\n")
    with pytest.raises(mend.InputError, match="line 3"):
        mend.read_obj(bad)
    with pytest.raises(FileNotFoundError):
        mend.read_obj(tmp_path / "none.obj")
