"""Tests for motiongraph.core.graphfile: the binary container for baked motion graphs."""

from __future__ import annotations

import hashlib
import json
import mmap
import os
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

from motiongraph.core import graphfile
from motiongraph.core.errors import GraphFileError
from motiongraph.core.graphfile import (
    ALIGNMENT,
    FORMAT_VERSION,
    MAGIC,
    GraphFile,
    file_sha256,
    read_graph_file,
    write_graph_file,
)

PREAMBLE = struct.Struct("<8sIQQ")  # magic, version, header length, file size


def sample_arrays() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(7)
    return {
        "frames": rng.standard_normal((5, 3, 4)).astype(np.float32),
        "clip_start": np.array([0, 3, 5], dtype=np.int64),
        "edge_ok": np.array([True, False, True, True]),
        "labels": np.arange(7, dtype=np.uint8),
        "nothing": np.zeros((0, 3)),
        "fps": np.array(120.0),
        "weights": np.array([1 + 2j, -0.5j], dtype=np.complex64),
    }


def sample_meta() -> dict:
    return {
        "build": {"threshold": 0.25, "window": 10, "prune": True, "tags": ["walk", "run"]},
        "sources": [{"file": "walk_01.amc", "sha256": "ab" * 32}, {"file": "café.bvh"}],
        "note": None,
        "fps": 120,
    }


def write_sample(tmp_path: Path, name: str = "g.mgraph") -> Path:
    path = tmp_path / name
    write_graph_file(path, sample_arrays(), sample_meta())
    return path


def header_of(path: Path) -> dict:
    data = path.read_bytes()
    _, _, header_len, _ = PREAMBLE.unpack_from(data)
    return json.loads(data[PREAMBLE.size : PREAMBLE.size + header_len])


def with_crc(body: bytes) -> bytes:
    """``body`` followed by its CRC-32 trailer, as the writer would end it."""
    return body + struct.pack("<I", zlib.crc32(body))


def replace_header(path: Path, raw: bytes, header_len: int | None = None) -> None:
    """Put ``raw`` in place of the header (space-padded) and fix the checksum.

    The data section stays where it was, so ``raw`` must fit before it.
    """
    data = bytearray(path.read_bytes())
    magic, version, old_len, size = PREAMBLE.unpack_from(data)
    data_start = -(-(PREAMBLE.size + old_len) // ALIGNMENT) * ALIGNMENT
    room = data_start - PREAMBLE.size
    assert len(raw) <= room, "test header does not fit"
    data[PREAMBLE.size : data_start] = raw.ljust(room, b" ")
    PREAMBLE.pack_into(data, 0, magic, version, room if header_len is None else header_len, size)
    path.write_bytes(with_crc(bytes(data[:-4])))


def patch_header(path: Path, change) -> None:
    """Apply ``change(doc)`` to the header JSON; meta is dropped to make room for it."""
    doc = header_of(path)
    doc["meta"] = {}
    change(doc)
    replace_header(path, json.dumps(doc).encode())


def expect_error(path: Path, match: str, use_mmap: bool = True) -> str:
    """Reading ``path`` raises GraphFileError matching ``match``, as one line naming it."""
    with pytest.raises(GraphFileError, match=match) as info:
        read_graph_file(path, mmap=use_mmap)
    message = str(info.value)
    assert "\n" not in message
    assert str(path) in message
    return message


def buffer_owner(arr: np.ndarray) -> object:
    """The object whose memory ``arr`` views (following views and memoryviews)."""
    base: object = arr
    while isinstance(base, np.ndarray):
        base = base.base
    if isinstance(base, memoryview):
        base = base.obj
    return base


# --------------------------------------------------------------------------- round trip


@pytest.mark.parametrize("use_mmap", [True, False])
def test_round_trip_preserves_arrays_dtypes_shapes_and_meta(tmp_path, use_mmap):
    path = write_sample(tmp_path)
    graph = read_graph_file(path, mmap=use_mmap)
    assert isinstance(graph, GraphFile)
    assert graph.version == FORMAT_VERSION
    assert graph.path == path
    expected = sample_arrays()
    assert set(graph.arrays) == set(expected)
    for name, arr in expected.items():
        got = graph.arrays[name]
        assert got.dtype == arr.dtype, name
        assert got.shape == arr.shape, name
        np.testing.assert_array_equal(got, arr)
    assert graph.arrays["fps"].ndim == 0
    assert graph.meta == sample_meta()


@pytest.mark.parametrize("use_mmap", [True, False])
def test_arrays_are_read_only_zero_copy_views(tmp_path, use_mmap, monkeypatch):
    monkeypatch.setattr(graphfile, "MMAP_MIN_BYTES", 0)  # map even a small file
    graph = read_graph_file(write_sample(tmp_path), mmap=use_mmap)
    for name, arr in graph.arrays.items():
        assert not arr.flags.writeable, name
        if arr.size:
            owner = buffer_owner(arr)
            assert isinstance(owner, mmap.mmap if use_mmap else bytes), name
    with pytest.raises(ValueError, match="read-only"):
        graph.arrays["frames"][0, 0, 0] = 1.0


def test_all_arrays_share_one_memory_map(tmp_path, monkeypatch):
    monkeypatch.setattr(graphfile, "MMAP_MIN_BYTES", 0)
    graph = read_graph_file(write_sample(tmp_path))
    owners = {id(buffer_owner(a)) for a in graph.arrays.values() if a.size}
    assert len(owners) == 1


def test_overwriting_a_loaded_file_in_place_leaves_its_arrays_intact(tmp_path):
    path = write_sample(tmp_path)
    graph = read_graph_file(path)
    before = {name: arr.copy() for name, arr in graph.arrays.items()}
    with open(path, "r+b") as handle:  # in place: same inode, truncated, then rewritten
        handle.truncate(0)
        handle.write(b"\0" * 100)
    for name, arr in graph.arrays.items():
        np.testing.assert_array_equal(arr, before[name])


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path):
    path = tmp_path / "g.mgraph"
    os.mkfifo(path)
    expect_error(path, "not a regular file, so not a graph file")


def test_meta_tuples_and_numpy_scalars_come_back_as_json_values(tmp_path):
    path = tmp_path / "g.mgraph"
    write_graph_file(path, {}, {"pair": (1, 2), "k": np.int64(3), "x": np.float32(0.5)})
    assert read_graph_file(path).meta == {"pair": [1, 2], "k": 3, "x": 0.5}


def test_no_arrays_round_trips(tmp_path):
    path = tmp_path / "g.mgraph"
    write_graph_file(path, {}, {"empty": True})
    graph = read_graph_file(path)
    assert graph.arrays == {}
    assert graph.meta == {"empty": True}


def test_big_endian_and_non_contiguous_arrays_are_stored_little_endian_c_order(tmp_path):
    path = tmp_path / "g.mgraph"
    big = np.arange(6, dtype=">i4").reshape(2, 3)
    strided = np.arange(20, dtype=np.float64).reshape(4, 5)[:, ::2]
    write_graph_file(path, {"big": big, "strided": strided}, {})
    graph = read_graph_file(path)
    assert graph.arrays["big"].dtype.str == "<i4"
    np.testing.assert_array_equal(graph.arrays["big"], big)
    np.testing.assert_array_equal(graph.arrays["strided"], strided)
    assert graph.arrays["strided"].flags.c_contiguous
    entries = {e["name"]: e for e in header_of(path)["arrays"]}
    assert entries["big"]["dtype"] == "<i4"


# --------------------------------------------------------------------------- layout


def test_every_array_offset_is_a_multiple_of_64(tmp_path):
    path = write_sample(tmp_path)
    entries = header_of(path)["arrays"]
    assert len(entries) == len(sample_arrays())
    for entry in entries:
        assert entry["offset"] % 64 == 0, entry["name"]
    for name, arr in read_graph_file(path).arrays.items():
        if arr.size:
            assert arr.ctypes.data % 64 == 0, name


def test_preamble_header_and_trailer_follow_the_documented_layout(tmp_path):
    path = write_sample(tmp_path)
    data = path.read_bytes()
    magic, version, header_len, size = PREAMBLE.unpack_from(data)
    assert magic == MAGIC
    assert len(MAGIC) == 8
    assert version == FORMAT_VERSION == 2
    assert size == len(data)
    doc = json.loads(data[PREAMBLE.size : PREAMBLE.size + header_len].decode("utf-8"))
    assert set(doc) == {"arrays", "file_size", "meta"}
    assert doc["file_size"] == len(data)
    assert [e["name"] for e in doc["arrays"]] == sorted(sample_arrays())
    frames = next(e for e in doc["arrays"] if e["name"] == "frames")
    assert frames == {
        "dtype": "<f4",
        "name": "frames",
        "nbytes": 5 * 3 * 4 * 4,
        "offset": frames["offset"],
        "shape": [5, 3, 4],
    }
    stored = np.frombuffer(data, "<f4", count=60, offset=frames["offset"]).reshape(5, 3, 4)
    np.testing.assert_array_equal(stored, sample_arrays()["frames"])
    assert struct.unpack("<I", data[-4:])[0] == zlib.crc32(data[:-4])
    # Padding between header and first payload is zeros.
    first = min(e["offset"] for e in doc["arrays"])
    assert set(data[PREAMBLE.size + header_len : first]) <= {0}


def test_same_input_gives_byte_identical_file(tmp_path):
    first = write_sample(tmp_path, "a.mgraph")
    second = write_sample(tmp_path, "b.mgraph")
    assert first.read_bytes() == second.read_bytes()


def test_insertion_order_of_arrays_and_meta_does_not_change_the_bytes(tmp_path):
    arrays = sample_arrays()
    meta = sample_meta()
    write_graph_file(tmp_path / "a.mgraph", arrays, meta)
    write_graph_file(
        tmp_path / "b.mgraph",
        dict(reversed(list(arrays.items()))),
        dict(reversed(list(meta.items()))),
    )
    assert (tmp_path / "a.mgraph").read_bytes() == (tmp_path / "b.mgraph").read_bytes()


# --------------------------------------------------------------------------- bad files


def test_wrong_magic_is_not_a_graph_file(tmp_path):
    path = tmp_path / "g.mgraph"
    path.write_bytes(b"\x00\x01\x02\x03" * 20)
    message = expect_error(path, "not a motiongraph graph file")
    assert r"\x00\x01\x02\x03" in message


def test_text_file_is_reported_as_text(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("some notes about a walk\n")
    message = expect_error(path, "not a motiongraph graph file.*looks like a text file")
    assert "some not" in message


@pytest.mark.parametrize("text, kind", [
    ("HIERARCHY\nROOT Hips\n{\n", "a BVH clip"),
    ("\ufeffHIERARCHY\nROOT Hips\n", "a BVH clip"),
    ("# AST/ASF file generated using VICON BodyLanguage\n:version 1.10\n", "an ASF skeleton"),
    (":version 1.10\n:name VICON\n", "an ASF skeleton"),
    ("#!OML:ASF F:\\x.ASF\n:FULLY-SPECIFIED\n", "an AMC clip"),
    (":FULLY-SPECIFIED\n:DEGREES\n1\n", "an AMC clip"),
])
def test_a_mocap_clip_given_as_a_graph_is_named_and_the_right_tool_suggested(tmp_path, text,
                                                                                 kind):
    path = tmp_path / "clip"
    path.write_text(text, encoding="utf-8")
    message = expect_error(path, f"looks like {kind}, not a graph")
    assert "mgbuild" in message and "mgview" in message


def test_npz_file_is_recognised(tmp_path):
    path = tmp_path / "g.npz"
    np.savez(path, x=np.arange(3))
    expect_error(path, "looks like a zip archive")


def test_newer_version_asks_to_upgrade_or_rebuild(tmp_path):
    path = write_sample(tmp_path)
    data = bytearray(path.read_bytes())
    struct.pack_into("<I", data, 8, 3)
    path.write_bytes(bytes(data))
    expect_error(
        path,
        r"written by a newer motiongraph \(format 3\); this one reads format 2: "
        "upgrade motiongraph or rebuild the graph with mgbuild",
    )


def test_version_zero_is_corrupt(tmp_path):
    path = write_sample(tmp_path)
    data = bytearray(path.read_bytes())
    struct.pack_into("<I", data, 8, 0)
    path.write_bytes(bytes(data))
    expect_error(path, "corrupt: format version 0")


@pytest.mark.parametrize("where", ["magic", "preamble", "header", "payload", "last byte"])
def test_truncated_file_is_reported_with_sizes(tmp_path, where):
    path = write_sample(tmp_path)
    data = path.read_bytes()
    header_len = PREAMBLE.unpack_from(data)[2]
    frames = next(e for e in header_of(path)["arrays"] if e["name"] == "frames")
    cut = {
        "magic": 5,
        "preamble": 20,
        "header": PREAMBLE.size + header_len // 2,
        "payload": frames["offset"] + frames["nbytes"] // 2,
        "last byte": len(data) - 1,
    }[where]
    path.write_bytes(data[:cut])
    if cut < PREAMBLE.size:
        expect_error(path, f"truncated: found {cut} bytes")
    else:
        expect_error(path, f"truncated: expected {len(data)} bytes, found {cut}")


def test_extra_bytes_at_the_end_are_corrupt(tmp_path):
    path = write_sample(tmp_path)
    size = path.stat().st_size
    with open(path, "ab") as handle:
        handle.write(b"\x00")
    expect_error(path, rf"corrupt: expected {size} bytes, found {size + 1}")


@pytest.mark.parametrize("where", ["header", "padding", "payload", "checksum"])
@pytest.mark.parametrize("use_mmap", [True, False])
def test_flipped_byte_is_a_checksum_mismatch(tmp_path, where, use_mmap):
    path = write_sample(tmp_path)
    data = bytearray(path.read_bytes())
    header_len = PREAMBLE.unpack_from(data)[2]
    first = min(e["offset"] for e in header_of(path)["arrays"])
    pos = {
        "header": PREAMBLE.size + 10,
        "padding": PREAMBLE.size + header_len,
        "payload": first + 1,
        "checksum": len(data) - 2,
    }[where]
    assert pos < first or where in ("payload", "checksum")
    data[pos] ^= 0x20
    path.write_bytes(bytes(data))
    expect_error(path, "corrupt: checksum mismatch; rebuild it with mgbuild", use_mmap)


def test_empty_file(tmp_path):
    path = tmp_path / "g.mgraph"
    path.write_bytes(b"")
    expect_error(path, r"empty file \(0 bytes\)")


def test_directory(tmp_path):
    expect_error(tmp_path, "is a directory")


def test_missing_file(tmp_path):
    expect_error(tmp_path / "nope.mgraph", "cannot read: no such file")


def test_permission_denied(tmp_path, monkeypatch):
    path = write_sample(tmp_path)

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    # Patched rather than chmod-ed, so the test also holds when run as root.
    monkeypatch.setattr(graphfile.os, "open", refuse)
    expect_error(path, "cannot read: permission denied")


def test_malformed_header_json(tmp_path):
    path = write_sample(tmp_path)
    replace_header(path, b'{"arrays": [')
    expect_error(path, "corrupt header: not valid UTF-8 JSON")


def test_header_that_is_not_utf8(tmp_path):
    path = write_sample(tmp_path)
    replace_header(path, b'{"arrays": "\xff\xfe"}')
    expect_error(path, "corrupt header: not valid UTF-8 JSON")


def test_header_that_is_not_an_object(tmp_path):
    path = write_sample(tmp_path)
    replace_header(path, b"[1, 2, 3]")
    expect_error(path, "corrupt header: expected a JSON object, found list")


def test_header_length_past_the_end(tmp_path):
    path = write_sample(tmp_path)
    replace_header(path, b"{}", header_len=10**9)
    expect_error(path, "corrupt header: header length 1000000000 runs past the end")


def test_header_missing_a_key(tmp_path):
    path = write_sample(tmp_path)
    patch_header(path, lambda doc: doc.pop("arrays"))
    expect_error(path, "corrupt header: missing or invalid 'arrays'")


def test_header_file_size_disagrees_with_preamble(tmp_path):
    path = write_sample(tmp_path)
    patch_header(path, lambda doc: doc.update(file_size=doc["file_size"] + 64))
    expect_error(path, "corrupt header: file_size .* disagrees")


def frames_entry(doc: dict) -> dict:
    return next(e for e in doc["arrays"] if e["name"] == "frames")


def test_array_offset_out_of_range(tmp_path):
    path = write_sample(tmp_path)
    patch_header(path, lambda doc: frames_entry(doc).update(offset=64 * 10**6))
    expect_error(path, "corrupt header: array 'frames' bytes .* lie outside the data section")


def test_array_offset_inside_the_header(tmp_path):
    path = write_sample(tmp_path)
    patch_header(path, lambda doc: frames_entry(doc).update(offset=0))
    expect_error(path, "corrupt header: array 'frames' bytes .* lie outside the data section")


def test_array_size_disagrees_with_shape(tmp_path):
    path = write_sample(tmp_path)
    patch_header(path, lambda doc: frames_entry(doc).update(shape=[5, 3, 5]))
    expect_error(path, "corrupt header: array 'frames' of shape .* needs 300 bytes")


def test_array_with_negative_dimension(tmp_path):
    path = write_sample(tmp_path)
    patch_header(path, lambda doc: frames_entry(doc).update(shape=[-5, 3, 4]))
    expect_error(path, "corrupt header: array 'frames' has invalid shape")


def test_misaligned_array_offset(tmp_path):
    path = write_sample(tmp_path)
    patch_header(path, lambda doc: frames_entry(doc).update(offset=frames_entry(doc)["offset"] + 4))
    expect_error(path, "not a multiple of 64")


def test_overlapping_arrays(tmp_path):
    path = write_sample(tmp_path)

    def overlap(doc):
        entry = next(e for e in doc["arrays"] if e["name"] == "labels")
        entry["offset"] = frames_entry(doc)["offset"]

    patch_header(path, overlap)
    expect_error(path, "corrupt header: arrays .* overlap")


def test_duplicate_array_names(tmp_path):
    path = write_sample(tmp_path)
    patch_header(path, lambda doc: doc["arrays"].append(dict(frames_entry(doc))))
    expect_error(path, "corrupt header: array 'frames' appears twice")


@pytest.mark.parametrize("dtype", ["|O", "<U4", ">f4", "<f16", "float32", 7])
def test_unknown_dtype(tmp_path, dtype):
    path = write_sample(tmp_path)
    patch_header(path, lambda doc: frames_entry(doc).update(dtype=dtype))
    expect_error(path, "corrupt header: array 'frames' has unknown dtype")


@pytest.mark.parametrize("seed", [0, 1])
def test_random_single_byte_flips_are_always_detected(tmp_path, seed):
    path = write_sample(tmp_path)
    good = path.read_bytes()
    rng = np.random.default_rng(seed)
    positions = rng.integers(0, len(good), size=200)
    masks = rng.integers(1, 256, size=200)
    for pos, mask in zip(positions.tolist(), masks.tolist(), strict=True):
        bad = bytearray(good)
        bad[pos] ^= mask
        path.write_bytes(bytes(bad))
        try:
            read_graph_file(path)
        except GraphFileError:
            continue
        pytest.fail(f"flipping byte {pos} with {mask:#04x} was not detected")


# --------------------------------------------------------------------------- writing


def assert_only(folder: Path, *names: str) -> None:
    """``folder`` holds exactly ``names``: no target and no temporary file left over."""
    assert sorted(p.name for p in folder.iterdir()) == sorted(names)


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        (np.array([1, "a", None], dtype=object), "dtype object"),
        (np.array(["walk", "run"]), "only bool, integer, float and complex"),
        (np.zeros(2, dtype=[("x", "<f4")]), "only bool, integer, float and complex"),
        (np.array([1.0], dtype=np.longdouble), "only bool, integer, float and complex"),
        ([1.0, 2.0], "must be a numpy array, not list"),
    ],
)
def test_unstorable_array_is_rejected_before_any_file_is_made(tmp_path, bad, match):
    if isinstance(bad, np.ndarray) and bad.dtype == np.float64:
        pytest.skip("np.longdouble is float64 on this platform, so it is storable")
    path = tmp_path / "g.mgraph"
    with pytest.raises(TypeError, match=match):
        write_graph_file(path, {"good": np.zeros(3), "bad": bad}, {})
    assert_only(tmp_path)


@pytest.mark.parametrize(
    ("meta", "error", "match"),
    [
        ({"s": {1, 2}}, TypeError, r"meta\['s'\] is a set"),
        ({"a": np.zeros(3)}, TypeError, "store arrays in `arrays`"),
        ({"x": [0.0, float("nan")]}, ValueError, r"meta\['x'\]\[1\] is nan"),
        ({"inf": float("inf")}, ValueError, "NaN or inf"),
        ({1: "one"}, ValueError, "non-str key 1"),
    ],
)
def test_meta_that_json_cannot_store_is_rejected(tmp_path, meta, error, match):
    with pytest.raises(error, match=match):
        write_graph_file(tmp_path / "g.mgraph", {"x": np.zeros(2)}, meta)
    assert_only(tmp_path)


@pytest.mark.parametrize("name", ["", 3])
def test_bad_array_name_is_rejected(tmp_path, name):
    with pytest.raises(ValueError, match="array names must be non-empty strings"):
        write_graph_file(tmp_path / "g.mgraph", {name: np.zeros(2)}, {})
    assert_only(tmp_path)


def test_failure_midway_leaves_no_temp_file_and_keeps_the_existing_target(tmp_path, monkeypatch):
    path = write_graph_file_and_read(tmp_path, {"old": np.arange(4)})
    before = path.read_bytes()
    real_write = graphfile._write
    written_at_crash = []

    def write_then_fail(handle, data, crc):
        # Crash once the header and the first payloads are in the temporary file.
        if handle.tell() > 256:
            handle.flush()
            written_at_crash.append(handle.tell())
            raise RuntimeError("simulated crash")
        return real_write(handle, data, crc)

    monkeypatch.setattr(graphfile, "_write", write_then_fail)
    with pytest.raises(RuntimeError, match="simulated crash"):
        write_graph_file(path, sample_arrays(), sample_meta())
    assert written_at_crash
    assert path.read_bytes() == before
    assert_only(tmp_path, path.name)


def test_failure_midway_with_no_existing_target_leaves_nothing(tmp_path, monkeypatch):
    def fail(*args):
        raise RuntimeError("simulated crash")

    monkeypatch.setattr(graphfile, "_raw_bytes", fail)
    with pytest.raises(RuntimeError):
        write_graph_file(tmp_path / "g.mgraph", sample_arrays(), sample_meta())
    assert_only(tmp_path)


def test_disk_error_while_writing_is_a_graph_file_error(tmp_path, monkeypatch):
    path = write_graph_file_and_read(tmp_path, {"old": np.arange(4)})
    before = path.read_bytes()

    def disk_full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", disk_full)
    with pytest.raises(GraphFileError, match="cannot write graph file: no space left on device"):
        write_graph_file(path, sample_arrays(), sample_meta())
    assert path.read_bytes() == before
    assert_only(tmp_path, path.name)


def test_missing_output_folder_is_a_graph_file_error(tmp_path):
    with pytest.raises(GraphFileError, match="cannot write graph file: no such file"):
        write_graph_file(tmp_path / "missing" / "g.mgraph", {}, {})


def write_graph_file_and_read(tmp_path: Path, arrays: dict) -> Path:
    path = tmp_path / "g.mgraph"
    write_graph_file(path, arrays, {})
    assert set(read_graph_file(path).arrays) == set(arrays)
    return path


# --------------------------------------------------------------------------- file_sha256


def test_file_sha256_matches_hashlib(tmp_path):
    path = tmp_path / "walk.amc"
    data = bytes(range(256)) * 5000  # over one read chunk
    path.write_bytes(data)
    assert file_sha256(path) == hashlib.sha256(data).hexdigest()


def test_file_sha256_of_empty_file(tmp_path):
    path = tmp_path / "empty"
    path.write_bytes(b"")
    assert file_sha256(path) == hashlib.sha256(b"").hexdigest()


def test_file_sha256_of_missing_file_raises(tmp_path):
    with pytest.raises(GraphFileError, match=r"nope\.amc: cannot read: no such file"):
        file_sha256(tmp_path / "nope.amc")


def test_file_sha256_of_directory_raises(tmp_path):
    with pytest.raises(GraphFileError, match="is a directory"):
        file_sha256(tmp_path)
