"""LZF (liblzf) compression as used by PCD `binary_compressed`, in pure Python.

No LZF package on PyPI ships wheels, so this is a small implementation of the format: a stream
of literal runs (control byte < 32: copy ctrl + 1 bytes) and back references (3 high bits =
length - 2, 7 meaning an extra length byte follows; 13 bits = offset - 1 into the output)."""

from __future__ import annotations

_MAX_LITERAL = 32
_MAX_OFFSET = 1 << 13
_MAX_MATCH = 264  # (7 + 255) + 2


def decompress(data: bytes, size: int) -> bytes:
    """Decompresses an LZF stream whose uncompressed size is `size`; ValueError if corrupt."""
    src = memoryview(data)
    out = bytearray()
    i, n = 0, len(src)
    while i < n:
        ctrl = src[i]
        i += 1
        if ctrl < 32:  # literal run
            length = ctrl + 1
            if i + length > n:
                raise ValueError("literal run past the end of the compressed data")
            out += src[i : i + length]
            i += length
            continue
        length = ctrl >> 5
        if length == 7:
            if i >= n:
                raise ValueError("truncated back reference")
            length += src[i]
            i += 1
        if i >= n:
            raise ValueError("truncated back reference")
        ref = len(out) - ((ctrl & 0x1F) << 8) - src[i] - 1
        i += 1
        if ref < 0:
            raise ValueError("back reference before the start of the data")
        length += 2
        end = ref + length
        if end <= len(out):
            out += out[ref:end]
        else:  # overlapping copy repeats the last (len(out) - ref) bytes
            pattern = bytes(out[ref:])
            reps, rest = divmod(length, len(pattern))
            out += pattern * reps + pattern[:rest]
        if len(out) > size:
            break
    if len(out) != size:
        raise ValueError(f"decompressed to {len(out)} bytes, expected {size}")
    return bytes(out)


def compress(data: bytes) -> bytes:
    """Compresses with a greedy hash of 3-byte prefixes (like liblzf, without its speed)."""
    data = bytes(data)
    n = len(data)
    out = bytearray()
    literal_start = 0
    last_seen: dict[bytes, int] = {}
    i = 0
    while i + 2 < n:
        key = data[i : i + 3]
        ref = last_seen.get(key)
        last_seen[key] = i
        if ref is None or i - ref > _MAX_OFFSET:
            i += 1
            continue
        limit = min(_MAX_MATCH, n - i)
        length = 3
        while length < limit and data[ref + length] == data[i + length]:
            length += 1
        _emit_literals(out, data, literal_start, i)
        offset = i - ref - 1
        code = length - 2
        if code < 7:
            out.append((code << 5) | (offset >> 8))
        else:
            out.append((7 << 5) | (offset >> 8))
            out.append(code - 7)
        out.append(offset & 0xFF)
        i += length
        literal_start = i
    _emit_literals(out, data, literal_start, n)
    return bytes(out)


def _emit_literals(out: bytearray, data: bytes, start: int, end: int) -> None:
    while start < end:
        run = min(_MAX_LITERAL, end - start)
        out.append(run - 1)
        out += data[start : start + run]
        start += run
