"""PCD / PLY / scan-file reading and writing."""

from __future__ import annotations

import struct

import lzf  # python-neo-lzf, the codec pypcd4 uses for binary_compressed
import numpy as np
import pytest
from legofn.errors import InputError
from legofn.io import read_pcd, read_pcd_header, read_ply, read_points, write_pcd, write_ply


def _cloud(n: int = 500, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        "x": rng.uniform(-50, 50, n).astype(np.float32),
        "y": rng.uniform(-50, 50, n).astype(np.float32),
        "z": rng.uniform(-3, 10, n).astype(np.float32),
        "intensity": rng.uniform(0, 255, n).astype(np.float32),
        "ring": rng.integers(0, 64, n).astype(np.uint16),
        "t": rng.integers(0, 100_000_000, n).astype(np.uint32),
        "range": (rng.integers(0, 4000, n) * 0.25).astype(np.float64),
    }


def _compressed_pcd(path, stream: bytes, unpacked: int) -> None:
    """A binary_compressed PCD of one uint8 field whose LZF stream is given byte by byte."""
    header = (
        f"VERSION 0.7\nFIELDS b\nSIZE 1\nTYPE U\nCOUNT 1\nWIDTH {unpacked}\nHEIGHT 1\n"
        f"POINTS {unpacked}\nDATA binary_compressed\n"
    )
    path.write_bytes(header.encode() + struct.pack("<II", len(stream), unpacked) + stream)


def test_binary_compressed_decodes_literals_and_overlapping_back_references(tmp_path):
    stream = bytes([2]) + b"abc"  # literal run of 3
    stream += bytes([3 << 5, 2])  # length 3+2 from 3 bytes back: overlaps its own output
    stream += bytes([7 << 5, 10, 0])  # long reference: 7+10+2 bytes from 1 byte back
    path = tmp_path / "lzf.pcd"
    _compressed_pcd(path, stream, 27)
    assert read_pcd(path)["b"].tobytes() == b"abcabcab" + b"b" * 19
    _compressed_pcd(path, stream, 30)  # the size words promise more than the stream holds
    with pytest.raises(InputError, match="corrupt binary_compressed"):
        read_pcd(path)
    _compressed_pcd(path, bytes([3 << 5, 0]), 5)  # reference before the start
    with pytest.raises(InputError, match="corrupt binary_compressed"):
        read_pcd(path)


def test_binary_compressed_round_trip_compresses_repetitive_data(tmp_path):
    rng = np.random.default_rng(1)
    repetitive = np.repeat(rng.integers(0, 255, 300, dtype=np.uint8), 40)
    noise = rng.integers(0, 255, 5000, dtype=np.uint8)
    path = tmp_path / "b.pcd"
    for data in (repetitive, noise, noise[:0], noise[:1], np.concatenate([repetitive, noise])):
        write_pcd(path, {"b": data}, data="binary_compressed")
        np.testing.assert_array_equal(read_pcd(path)["b"], data)
    write_pcd(path, {"b": repetitive}, data="binary_compressed")
    assert read_pcd_header(path).data == "binary_compressed"
    assert path.stat().st_size < len(repetitive) / 5  # header included


@pytest.mark.parametrize("data", ["ascii", "binary", "binary_compressed"])
def test_pcd_round_trip_keeps_every_field_and_type(tmp_path, data):
    cloud = _cloud()
    cloud["normal"] = np.random.default_rng(2).normal(size=(500, 3)).astype(np.float32)
    path = tmp_path / f"{data}.pcd"
    write_pcd(path, cloud, data=data)
    back = read_pcd(path)
    assert list(back) == list(cloud)
    for name, values in cloud.items():
        assert back[name].dtype == values.dtype, name
        np.testing.assert_array_equal(back[name], values, err_msg=name)
    header = read_pcd_header(path)
    assert (header.points, header.data) == (500, data)


def test_binary_compressed_stores_a_multi_count_field_point_by_point(tmp_path):
    """PCL stores a COUNT 3 field's plane as x0 y0 z0 x1 y1 z1 ...; the file must match it."""
    normal = np.repeat(np.arange(60, dtype="<f4").reshape(20, 3), 5, axis=0)  # compressible
    path = tmp_path / "normals.pcd"
    write_pcd(path, {"normal": normal}, data="binary_compressed")
    raw = path.read_bytes()
    body = raw[raw.index(b"DATA binary_compressed\n") + 23 :]
    packed, unpacked = struct.unpack("<II", body[:8])
    assert lzf.decompress(body[8 : 8 + packed], unpacked) == normal.tobytes()
    np.testing.assert_array_equal(read_pcd(path)["normal"], normal)


def test_pcd_reads_organized_cloud_with_padding_and_nan(tmp_path):
    values = np.arange(2 * 3 * 4, dtype=np.float32).reshape(6, 4)
    values[2, 0] = np.nan
    header = (
        "VERSION .7\nFIELDS x y z _\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
        "WIDTH 3\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 6\nDATA binary\n"
    )
    path = tmp_path / "organized.pcd"
    path.write_bytes(header.encode() + values.tobytes())
    fields = read_pcd(path)
    assert list(fields) == ["x", "y", "z"]
    np.testing.assert_array_equal(fields["z"], values[:, 2])
    assert np.isnan(fields["x"][2])


def test_pcd_truncated_data_is_an_input_error(tmp_path):
    path = tmp_path / "cut.pcd"
    write_pcd(path, np.ones((100, 3)))
    path.write_bytes(path.read_bytes()[:-10])
    with pytest.raises(InputError, match="truncated"):
        read_pcd(path)


@pytest.mark.parametrize("binary", [True, False])
def test_ply_round_trip(tmp_path, binary):
    cloud = _cloud(300, seed=3)
    path = tmp_path / "cloud.ply"
    write_ply(path, cloud, binary=binary)
    back = read_ply(path)
    assert list(back) == list(cloud)
    for name, values in cloud.items():
        np.testing.assert_array_equal(back[name], values, err_msg=name)


def test_ply_ascii_with_faces_and_big_endian(tmp_path):
    ascii_ply = (
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nproperty uchar reflectivity\nelement face 1\n"
        "property list uchar int vertex_indices\nend_header\n"
        "0 0 0 10\n1 0 0 20\n0 1 0.5 30\n3 0 1 2\n"
    )
    (tmp_path / "a.ply").write_text(ascii_ply)
    fields = read_ply(tmp_path / "a.ply")
    np.testing.assert_array_equal(fields["z"], [0, 0, 0.5])
    np.testing.assert_array_equal(fields["reflectivity"], [10, 20, 30])
    header = "ply\nformat binary_big_endian 1.0\nelement vertex 2\nproperty double x\n"
    header += "property double y\nproperty double z\nend_header\n"
    body = np.array([[1.5, -2, 3], [4, 5, 6.25]], dtype=">f8").tobytes()
    (tmp_path / "b.ply").write_bytes(header.encode() + body)
    fields = read_ply(tmp_path / "b.ply")
    np.testing.assert_array_equal(fields["x"], [1.5, 4])
    np.testing.assert_array_equal(fields["z"], [3, 6.25])


def test_writers_are_atomic_and_keep_the_old_file_on_failure(tmp_path, monkeypatch):
    path = tmp_path / "map.pcd"
    write_pcd(path, np.zeros((10, 3)))
    before = path.read_bytes()

    def fail(_):
        raise RuntimeError("disk full")

    monkeypatch.setattr(lzf, "compress", fail)
    with pytest.raises(RuntimeError):
        write_pcd(path, np.ones((20, 3)), data="binary_compressed")
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.pcd"]  # no temporary left over
    with pytest.raises(InputError, match="does not exist"):
        write_ply(tmp_path / "missing" / "map.ply", np.zeros((2, 3)))


def test_read_points_kitti_and_nclt_bin_and_npy(tmp_path):
    rng = np.random.default_rng(4)
    scan = np.column_stack([rng.uniform(-80, 80, (1000, 3)), rng.uniform(0, 1, 1000)])
    scan = scan.astype(np.float32)
    scan.tofile(tmp_path / "000000.bin")
    fields = read_points(tmp_path / "000000.bin")
    np.testing.assert_array_equal(fields["x"], scan[:, 0])
    np.testing.assert_array_equal(fields["intensity"], scan[:, 3])

    # NCLT: 8 bytes a point; 1000 points are also 500 "KITTI points" by size alone.
    xyz_m = rng.uniform(-60, 60, (1000, 3))
    packed = np.zeros(1000, dtype=[("xyz", "<u2", 3), ("i", "u1"), ("l", "u1")])
    packed["xyz"] = np.round((xyz_m + 100.0) / 0.005)
    packed["i"] = rng.integers(0, 255, 1000)
    packed["l"] = rng.integers(0, 32, 1000)
    packed.tofile(tmp_path / "nclt.bin")
    fields = read_points(tmp_path / "nclt.bin")
    np.testing.assert_allclose(fields["y"], xyz_m[:, 1], atol=0.0026)
    np.testing.assert_array_equal(fields["ring"], packed["l"])

    np.save(tmp_path / "s.npy", scan)
    assert list(read_points(tmp_path / "s.npy")) == ["x", "y", "z", "intensity"]
    structured = np.zeros(5, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("ring", "u2")])
    np.save(tmp_path / "r.npy", structured)
    assert list(read_points(tmp_path / "r.npy")) == ["x", "y", "z", "ring"]


@pytest.mark.parametrize("padding_stored", [True, False])
def test_pcd_binary_compressed_with_padding_fields(tmp_path, padding_stored):
    x = np.arange(6, dtype="<f4")
    rgb = np.arange(6, dtype="<u4") * 7
    soa = x.tobytes() + (np.zeros(6, "<f4").tobytes() if padding_stored else b"") + rgb.tobytes()
    packed = lzf.compress(soa, 2 * len(soa))  # room to grow: 48 bytes with few repeats
    header = (
        "VERSION 0.7\nFIELDS x _ rgb\nSIZE 4 4 4\nTYPE F F U\nCOUNT 1 1 1\nWIDTH 6\nHEIGHT 1\n"
        "POINTS 6\nDATA binary_compressed\n"
    )
    path = tmp_path / "padded.pcd"
    path.write_bytes(header.encode() + struct.pack("<II", len(packed), len(soa)) + packed)
    fields = read_pcd(path)
    assert list(fields) == ["x", "rgb"]
    np.testing.assert_array_equal(fields["x"], x)
    np.testing.assert_array_equal(fields["rgb"], rgb)
