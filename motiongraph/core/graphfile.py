"""The versioned binary container for baked motion graphs (``.mgraph`` files).

A graph file holds a set of named numeric arrays plus a JSON metadata dict. It is written
once by ``mgbuild`` and read by the runtime: into memory, or memory-mapped when it is large.
This module is the only place that writes or reads the format; it knows nothing about
what the arrays mean.

File layout (all integers little-endian)::

    offset  size  field
    0       8     MAGIC  b"\\x89MGR\\r\\n\\x1a\\n"
    8       4     format version, uint32 (FORMAT_VERSION)
    12      8     header length H in bytes, uint64
    20      8     total file size S in bytes, uint64
    28      H     header, UTF-8 JSON (see below)
    28+H    ...   zero padding to a multiple of ALIGNMENT (64)
    ...           array payloads in name order, each starting on a multiple of 64,
                  zero padding between them, C order, little-endian
    S-4     4     CRC-32 (zlib.crc32) of bytes [0, S-4), uint32

The header is ``{"arrays": [...], "file_size": S, "meta": {...}}`` with keys sorted and
each array entry ``{"dtype": "<f4", "name": ..., "nbytes": ..., "offset": ..., "shape": [...]}``.
``offset`` is from the start of the file. The file size is recorded in the fixed
preamble (so truncation is caught before anything else is read) and again in the header.

Determinism: arrays are stored sorted by name (not in insertion order, so two dicts with
the same contents give the same bytes), the JSON has sorted keys and no whitespace, there
are no timestamps and all padding is zero bytes. The same inputs give a byte-identical file.

Examples
--------
>>> import numpy as np
>>> write_graph_file("walk.mgraph", {"frames": np.zeros((120, 31, 4), np.float32)},
...                  {"fps": 120})  # doctest: +SKIP
>>> g = read_graph_file("walk.mgraph")  # doctest: +SKIP
>>> g.arrays["frames"].shape, g.meta["fps"]  # doctest: +SKIP
((120, 31, 4), 120)
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import mmap as _mmap
import os
import stat
import struct
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from motiongraph.core.atomic import atomic_open
from motiongraph.core.errors import GraphFileError

#: The first 8 bytes of every graph file. Built like PNG's signature: the non-ASCII 0x89
#: makes a text file (BVH, ASF, JSON, ...) never match and flags 7-bit transfers; "\r\n"
#: and the lone "\n" catch line-ending conversion; 0x1a stops ``type`` on Windows.
MAGIC: bytes = b"\x89MGR\r\n\x1a\n"

#: The newest format version this module writes and reads. Bump it for any layout change.
#: 2: a graph may hold baked control policies (``policy_*`` arrays and ``meta["policies"]``,
#: see :func:`motiongraph.core.graphschema.check_policies`); files of format 1 still load
#: and have none.
FORMAT_VERSION: int = 2

#: Every array payload starts on a multiple of this many bytes (a cache line, and enough
#: for any SIMD load), measured from the file start; mmap bases are page-aligned.
ALIGNMENT: int = 64

# magic, version (uint32), header length (uint64), file size (uint64).
_PREAMBLE = struct.Struct("<8sIQQ")
# CRC-32 of everything before it. CRC-32 is chosen over a cryptographic hash because it
# is guaranteed (not just overwhelmingly likely) to detect any error burst of up to 32
# bits, so any single flipped byte, and it is the fastest option in the standard
# library (about 3 ms for 10 MB, under half the time of SHA-256). Random multi-byte
# corruption slips past it with probability 2**-32. Tampering is not the threat here.
_TRAILER = struct.Struct("<I")
_MIN_SIZE = _PREAMBLE.size + _TRAILER.size

# Numeric and bool dtypes, as little-endian numpy dtype strings. A whitelist, so a header
# can never make the reader build an object, string or platform-dependent dtype
# (``np.longdouble`` differs between platforms, so it is not portable).
_DTYPES: frozenset[str] = frozenset(
    np.dtype(code).newbyteorder("<").str
    for code in "? i1 i2 i4 i8 u1 u2 u4 u8 f2 f4 f8 c8 c16".split()
)

_CHUNK = 1 << 20

#: Files up to this size are read into memory even with ``mmap=True``: a map of the file
#: dies with SIGBUS when the file is truncated or overwritten in place, and reading a file
#: costs little more than the checksum pass that touches every byte anyway. The buffer is
#: aligned so that the arrays keep the file's 64-byte alignment.
MMAP_MIN_BYTES: int = 256 << 20

# Opening a FIFO for reading blocks until a writer appears; O_NONBLOCK returns at once, so
# the regular-file check comes before any read. It has no effect on regular files.
_OPEN_FLAGS = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)


@dataclass(frozen=True, eq=False)
class GraphFile:
    """A graph file as read by :func:`read_graph_file`.

    Attributes
    ----------
    arrays : dict of str to numpy.ndarray
        The stored arrays, read-only views over the file's bytes (memory-mapped when read
        with ``mmap=True``), with the dtypes and shapes they were written with
        (byte order little-endian).
    meta : dict
        The metadata dict, as JSON gives it back (tuples come back as lists).
    version : int
        The format version of the file.
    path : pathlib.Path
        The file that was read.
    """

    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]
    version: int
    path: Path

    def __repr__(self) -> str:
        names = ", ".join(sorted(self.arrays))
        return f"GraphFile(path={str(self.path)!r}, version={self.version}, arrays=[{names}])"


# --------------------------------------------------------------------------- writing


def write_graph_file(
    path: str | os.PathLike[str],
    arrays: Mapping[str, np.ndarray],
    meta: Mapping[str, Any],
) -> None:
    """Write arrays and metadata to a graph file, atomically and deterministically.

    Everything is validated before the temporary file is created, so bad input leaves
    no file behind. The file is written to a temporary file beside ``path`` and renamed
    over it, so an existing ``path`` is either fully replaced or left untouched.

    Parameters
    ----------
    path : path-like
        Destination. Its folder must exist.
    arrays : mapping of str to numpy.ndarray
        Non-empty string names to arrays of any shape (including 0-d and empty) of a bool,
        integer, float or complex dtype. Stored C-contiguous and little-endian, sorted
        by name. Non-contiguous or big-endian arrays are copied first.
    meta : mapping
        JSON-serialisable metadata: str keys; values None, bool, int, finite float, str,
        list, tuple (read back as a list) or mapping. NumPy scalars are converted with
        ``.item()``.

    Raises
    ------
    TypeError
        An array is not a numpy array or has a non-numeric dtype (object, string, ...),
        or ``meta`` holds a value JSON cannot store.
    ValueError
        An array name is empty or not a str, or ``meta`` has a non-str key or a NaN/inf.
    GraphFileError
        The file cannot be written (missing folder, permission denied, disk full).
    """
    prepared = _prepare_arrays(arrays)
    meta_json = _jsonable(meta, "meta")
    if not isinstance(meta_json, dict):
        raise TypeError(f"meta must be a mapping, not {type(meta).__name__}")
    header, data_start, offsets, file_size = _layout(prepared, meta_json)

    preamble = _PREAMBLE.pack(MAGIC, FORMAT_VERSION, len(header), file_size)
    head = preamble + header
    head += bytes(data_start - len(head))
    try:
        with atomic_open(path, "wb") as handle:
            crc = _write(handle, head, 0)
            pos = len(head)
            for (_, arr), offset in zip(prepared, offsets, strict=True):
                crc = _write(handle, bytes(offset - pos), crc)
                crc = _write(handle, _raw_bytes(arr), crc)
                pos = offset + arr.nbytes
            handle.write(_TRAILER.pack(crc))
    except OSError as exc:
        raise GraphFileError(f"{path}: cannot write graph file: {_os_reason(exc)}") from exc


def _write(handle: Any, data: bytes | memoryview, crc: int) -> int:
    """Write ``data`` and return the running CRC-32 including it."""
    handle.write(data)
    return zlib.crc32(data, crc)


def _raw_bytes(arr: np.ndarray) -> memoryview:
    """The bytes of a C-contiguous array, without copying (works for 0-d and empty)."""
    return memoryview(arr.reshape(-1).view(np.uint8))


def _prepare_arrays(arrays: Mapping[str, np.ndarray]) -> list[tuple[str, np.ndarray]]:
    """Check names and dtypes; return ``(name, little-endian C array)`` sorted by name."""
    if not isinstance(arrays, Mapping):
        raise TypeError(f"arrays must be a mapping of name to array, not {type(arrays).__name__}")
    out = []
    for name, arr in arrays.items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"array names must be non-empty strings, not {name!r}")
        if not isinstance(arr, np.ndarray):
            raise TypeError(f"array {name!r} must be a numpy array, not {type(arr).__name__}")
        le = arr.dtype.newbyteorder("<")
        if le.str not in _DTYPES:
            raise TypeError(
                f"array {name!r} has dtype {arr.dtype} ({arr.dtype.str}); a graph file stores "
                "only bool, integer, float and complex arrays"
            )
        # Byte order is fixed to little-endian on disk so a file reads the same on any
        # machine; this copies only if the array is big-endian or not C-contiguous.
        # (Not np.ascontiguousarray, which turns a 0-d array into shape (1,).)
        out.append((name, arr.astype(le, order="C", copy=False)))
    out.sort(key=lambda item: item[0])
    return out


def _jsonable(obj: Any, where: str) -> Any:
    """A JSON-ready copy of ``obj``; raise naming the offending key path."""
    if obj is None or isinstance(obj, (bool, int, str)):
        return obj
    if isinstance(obj, float):
        # Strict JSON has no NaN or Infinity; rejecting them keeps the header readable
        # by any JSON tool, not only Python's lenient parser.
        if not math.isfinite(obj):
            raise ValueError(f"{where} is {obj}; JSON cannot store NaN or inf (use None)")
        return obj
    if isinstance(obj, np.generic) and obj.dtype.kind in "biuf":
        return _jsonable(obj.item(), where)
    if isinstance(obj, Mapping):
        out = {}
        for key, value in obj.items():
            if not isinstance(key, str):
                raise ValueError(f"{where} has a non-str key {key!r}; JSON keys are strings")
            out[key] = _jsonable(value, f"{where}[{key!r}]")
        return out
    if isinstance(obj, (list, tuple)):
        return [_jsonable(value, f"{where}[{i}]") for i, value in enumerate(obj)]
    hint = "; store arrays in `arrays`, not in meta" if isinstance(obj, np.ndarray) else ""
    raise TypeError(f"{where} is a {type(obj).__name__}, which JSON cannot store{hint}")


def _layout(
    prepared: list[tuple[str, np.ndarray]], meta: dict[str, Any]
) -> tuple[bytes, int, list[int], int]:
    """Header bytes, data start, array offsets and file size.

    The header holds the offsets and the file size, which depend on the header length,
    so iterate to a fixed point. Each pass can only grow the numbers, so it ends
    (normally after one or two passes) and is deterministic.
    """
    data_start = _align(_PREAMBLE.size)
    while True:
        offsets = []
        pos = data_start
        for _, arr in prepared:
            offsets.append(pos)
            pos = _align(pos + arr.nbytes)
        # The trailer follows the last payload directly; it needs no alignment.
        last_end = offsets[-1] + prepared[-1][1].nbytes if prepared else data_start
        file_size = last_end + _TRAILER.size
        entries = [
            {
                "dtype": arr.dtype.str,
                "name": name,
                "nbytes": arr.nbytes,
                "offset": offset,
                "shape": list(arr.shape),
            }
            for (name, arr), offset in zip(prepared, offsets, strict=True)
        ]
        doc = {"arrays": entries, "file_size": file_size, "meta": meta}
        header = json.dumps(
            doc, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False
        ).encode("utf-8")
        needed = _align(_PREAMBLE.size + len(header))
        if needed <= data_start:
            return header, data_start, offsets, file_size
        data_start = needed


def _align(n: int) -> int:
    return -(-n // ALIGNMENT) * ALIGNMENT


# --------------------------------------------------------------------------- reading


def read_graph_file(path: str | os.PathLike[str], mmap: bool = True) -> GraphFile:
    """Read and verify a graph file.

    Checks run in this order, each raising one clear line: the file can be opened and is a
    regular file, it is not empty, the magic, the format version, the file size recorded
    in the preamble (truncation), the CRC-32 over the whole file, then the header.

    Parameters
    ----------
    path : path-like
        The graph file.
    mmap : bool
        If True (the default), files larger than :data:`MMAP_MIN_BYTES` are memory-mapped
        read-only and the arrays are views over the map; smaller files, and every file if
        False, are read into memory and the arrays are views over that buffer.

    Returns
    -------
    GraphFile
        ``arrays`` (read-only views over one buffer), ``meta``, ``version`` and ``path``.

    Raises
    ------
    GraphFileError
        For every problem with the file: missing, a directory or another non-regular file
        (a FIFO, a device), unreadable, empty, not a graph file, a newer format, truncated,
        corrupt (checksum) or a malformed header.

    Notes
    -----
    A file read into memory is unaffected by anything that later happens to the file. A
    memory-mapped one stays valid while ``mgbuild`` replaces it, because writers rename a
    new file into place; overwriting it in place is what the size limit guards against.
    """
    path = Path(path)
    try:
        fd = os.open(path, _OPEN_FLAGS)
        with os.fdopen(fd, "rb") as handle:
            st = os.fstat(handle.fileno())
            if stat.S_ISDIR(st.st_mode):
                raise GraphFileError(f"{path}: is a directory, not a graph file")
            if not stat.S_ISREG(st.st_mode):
                raise GraphFileError(f"{path}: not a regular file, so not a graph file")
            first = handle.read(_PREAMBLE.size)
            expected_size = _check_preamble(path, first, st.st_size)
            buf: Any
            if mmap and expected_size > MMAP_MIN_BYTES:
                buf = _mmap.mmap(handle.fileno(), 0, access=_mmap.ACCESS_READ)
            elif mmap:
                buf = _read_aligned(path, handle, expected_size)
            else:
                handle.seek(0)
                buf = handle.read()
    except IsADirectoryError as exc:
        raise GraphFileError(f"{path}: is a directory, not a graph file") from exc
    except OSError as exc:
        raise GraphFileError(f"{path}: cannot read: {_os_reason(exc)}") from exc

    try:
        if len(buf) != expected_size:
            # The file changed between fstat and reading it.
            raise GraphFileError(
                f"{path}: truncated: expected {expected_size} bytes, found {len(buf)}; "
                "rebuild it with mgbuild"
            )
        _check_crc(path, buf, expected_size)
        _, version, header_len, _ = _PREAMBLE.unpack_from(buf)
        specs, meta = _parse(path, buf, header_len, expected_size)
    except BaseException:
        # No array view exists yet (they are made only after every check), so the map
        # can be closed now rather than left to the garbage collector.
        if isinstance(buf, _mmap.mmap):
            buf.close()
        raise
    arrays = {}
    for name, dtype, shape, offset in specs:
        arr = np.frombuffer(buf, dtype=dtype, count=math.prod(shape), offset=offset)
        arr = arr.reshape(shape)
        # Read-only: a memory map opened for reading must not be written, and bytes from
        # a plain read are shared by every view.
        arr.flags.writeable = False
        arrays[name] = arr
    return GraphFile(arrays=arrays, meta=meta, version=version, path=path)


def _read_aligned(path: Path, handle: Any, size: int) -> memoryview:
    """The ``size`` bytes of a file in memory, starting on a multiple of :data:`ALIGNMENT`."""
    raw = np.empty(size + ALIGNMENT, dtype=np.uint8)
    skip = -raw.ctypes.data % ALIGNMENT
    buf = memoryview(raw[skip : skip + size])
    handle.seek(0)
    done = 0
    while done < size:
        n = handle.readinto(buf[done:])
        if not n:
            # the file shrank since it was checked
            raise GraphFileError(
                f"{path}: truncated: expected {size} bytes, found {done}; "
                "rebuild it with mgbuild"
            )
        done += n
    return buf


def _check_preamble(path: Path, first: bytes, actual_size: int) -> int:
    """Check magic, version and size from the first bytes; return the expected size."""
    if actual_size == 0:
        raise GraphFileError(f"{path}: empty file (0 bytes), not a graph file")
    # A file shorter than the magic but matching its start is a truncated graph file.
    if first[: len(MAGIC)] != MAGIC[: len(first)]:
        raise GraphFileError(
            f"{path}: not a motiongraph graph file: it starts with {first[:8]!r}"
            f"{_what_is_it(first)}"
        )
    if len(first) < _PREAMBLE.size:
        raise GraphFileError(
            f"{path}: truncated: found {actual_size} bytes, fewer than the "
            f"{_PREAMBLE.size}-byte preamble of a graph file; rebuild it with mgbuild"
        )
    _, version, _, expected_size = _PREAMBLE.unpack(first)
    if version > FORMAT_VERSION:
        raise GraphFileError(
            f"{path}: written by a newer motiongraph (format {version}); this one reads "
            f"format {FORMAT_VERSION}: upgrade motiongraph or rebuild the graph with mgbuild"
        )
    if version < 1:
        raise GraphFileError(
            f"{path}: corrupt: format version {version} does not exist; rebuild it with mgbuild"
        )
    if actual_size < expected_size:
        raise GraphFileError(
            f"{path}: truncated: expected {expected_size} bytes, found {actual_size}; "
            "rebuild it with mgbuild"
        )
    if actual_size > expected_size:
        raise GraphFileError(
            f"{path}: corrupt: expected {expected_size} bytes, found {actual_size} "
            "(extra bytes at the end); rebuild it with mgbuild"
        )
    if expected_size < _MIN_SIZE:
        raise GraphFileError(
            f"{path}: corrupt: the recorded size {expected_size} is below the "
            f"{_MIN_SIZE}-byte minimum; rebuild it with mgbuild"
        )
    return expected_size


def _what_is_it(first: bytes) -> str:
    """A short guess at what a non-graph file is, for the error message."""
    known = {
        b"PK\x03\x04": "a zip archive (a NumPy .npz?)",
        b"\x93NUMPY": "a NumPy .npy file",
        b"\x1f\x8b": "a gzip file",
        b"\x80": "a Python pickle",
    }
    for prefix, what in known.items():
        if first.startswith(prefix):
            return f", which looks like {what}"
    clip = _mocap_kind(first)
    if clip:
        return (f", which looks like {clip}, not a graph: build a graph from clips with "
                f"mgbuild, or look at the clip with mgview")
    try:
        text = first.decode("utf-8")
    except UnicodeDecodeError:
        # A multi-byte character may be cut at the end of the sample; retry without it.
        try:
            text = first[:-3].decode("utf-8")
        except UnicodeDecodeError:
            return ""
    if text and all(ch.isprintable() or ch in "\t\r\n" for ch in text):
        return ", which looks like a text file"
    return ""


def _mocap_kind(first: bytes) -> str:
    """"a BVH clip" and the like when the first bytes are those of a mocap file, else ""."""
    head = first.lstrip(b"\xef\xbb\xbf").lstrip()
    if head.upper().startswith(b"HIERARCH"):
        return "a BVH clip"
    if head.startswith((b"# AST/ASF", b":version", b":name", b":units")):
        return "an ASF skeleton"
    if head.startswith((b":FULLY-SPECIFIED", b":DEGREES", b":RADIANS", b"#!OML:ASF")):
        return "an AMC clip"
    return ""


def _check_crc(path: Path, buf: Any, size: int) -> None:
    body = size - _TRAILER.size
    # A memoryview slice checks the mapped pages in place, without copying them.
    # Both views are released at once so that a memory map can be closed on error.
    with memoryview(buf) as view, view[:body] as covered:
        actual = zlib.crc32(covered)
    (stored,) = _TRAILER.unpack_from(buf, body)
    if actual != stored:
        raise GraphFileError(f"{path}: corrupt: checksum mismatch; rebuild it with mgbuild")


def _parse(
    path: Path, buf: Any, header_len: int, size: int
) -> tuple[list[tuple[str, np.dtype, tuple[int, ...], int]], dict[str, Any]]:
    """Decode and validate the header; return ``(name, dtype, shape, offset)`` and meta."""

    def bad(detail: str) -> GraphFileError:
        return GraphFileError(f"{path}: corrupt header: {detail}; rebuild it with mgbuild")

    header_end = _PREAMBLE.size + header_len
    body_end = size - _TRAILER.size
    if header_end > body_end:
        raise bad(f"header length {header_len} runs past the end of the file")
    try:
        doc = json.loads(bytes(buf[_PREAMBLE.size : header_end]).decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise bad(f"not valid UTF-8 JSON ({_first_line(exc)})") from None
    if not isinstance(doc, dict):
        raise bad(f"expected a JSON object, found {type(doc).__name__}")
    for key, kind in (("arrays", list), ("meta", dict), ("file_size", int)):
        if not isinstance(doc.get(key), kind) or isinstance(doc.get(key), bool):
            raise bad(f"missing or invalid {key!r}")
    if doc["file_size"] != size:
        raise bad(f"file_size {doc['file_size']} disagrees with the preamble's {size}")

    specs: list[tuple[str, np.dtype, tuple[int, ...], int]] = []
    names: set[str] = set()
    spans = []
    for i, entry in enumerate(doc["arrays"]):
        if not isinstance(entry, dict):
            raise bad(f"array entry {i} is not an object")
        name = entry.get("name")
        if not isinstance(name, str) or not name:
            raise bad(f"array entry {i} has no valid name")
        if name in names:
            raise bad(f"array {name!r} appears twice")
        names.add(name)
        dtype_str = entry.get("dtype")
        if dtype_str not in _DTYPES:
            raise bad(f"array {name!r} has unknown dtype {dtype_str!r}")
        dtype = np.dtype(dtype_str)
        shape = entry.get("shape")
        if not isinstance(shape, list) or not all(_is_count(n) for n in shape):
            raise bad(f"array {name!r} has invalid shape {shape!r}")
        offset, nbytes = entry.get("offset"), entry.get("nbytes")
        if not _is_count(offset) or not _is_count(nbytes):
            raise bad(f"array {name!r} has invalid offset {offset!r} or size {nbytes!r}")
        count = math.prod(shape)
        if nbytes != count * dtype.itemsize:
            raise bad(
                f"array {name!r} of shape {tuple(shape)} and dtype {dtype_str} needs "
                f"{count * dtype.itemsize} bytes, header says {nbytes}"
            )
        if offset % ALIGNMENT:
            raise bad(f"array {name!r} offset {offset} is not a multiple of {ALIGNMENT}")
        if offset < header_end or offset + nbytes > body_end:
            raise bad(
                f"array {name!r} bytes [{offset}, {offset + nbytes}) lie outside the data "
                f"section [{header_end}, {body_end})"
            )
        spans.append((offset, offset + nbytes, name))
        specs.append((name, dtype, tuple(shape), offset))
    spans.sort()
    for (_, end, first), (start, _, second) in itertools.pairwise(spans):
        if start < end:
            raise bad(f"arrays {first!r} and {second!r} overlap")
    return specs, doc["meta"]


def _is_count(value: Any) -> bool:
    """A non-negative JSON integer (JSON true/false are not counts)."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _first_line(exc: BaseException) -> str:
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def _os_reason(exc: OSError) -> str:
    """``strerror`` in lower case (e.g. "no such file or directory")."""
    reason = exc.strerror or type(exc).__name__
    return reason[:1].lower() + reason[1:]


# --------------------------------------------------------------------------- hashing


def file_sha256(path: str | os.PathLike[str]) -> str:
    """Hex SHA-256 of a file's bytes, read in 1 MiB chunks (for recording source files).

    Parameters
    ----------
    path : path-like
        Any readable file.

    Returns
    -------
    str
        64 lowercase hex digits.

    Raises
    ------
    GraphFileError
        The file is missing, a directory or unreadable.

    Examples
    --------
    >>> file_sha256("empty.txt")  # doctest: +SKIP
    'e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855'
    """
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as handle:
            while chunk := handle.read(_CHUNK):
                digest.update(chunk)
    except IsADirectoryError as exc:
        raise GraphFileError(f"{path}: is a directory, cannot hash it") from exc
    except OSError as exc:
        raise GraphFileError(f"{path}: cannot read: {_os_reason(exc)}") from exc
    return digest.hexdigest()
