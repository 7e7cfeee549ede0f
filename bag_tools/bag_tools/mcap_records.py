"""The MCAP format as the scanner reads it (pure): the magic, the records' opcodes and layouts,
and the readers of one record's header, strings, maps and a chunk's header, each checked
against the record's length (``CorruptError``; ``TruncatedError`` where the data end first).
What to do with a record, and with damage, is the scanner's (``scan``).
"""

from __future__ import annotations

import struct

from rosbags.rosbag2.storage_mcap import DECOMPRESSORS

MCAP_MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_METADATA, OP_DATA_END = 0x0C, 0x0F
REC_HEAD = struct.Struct("<BQ")  # opcode, body length
MSG_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
CHUNK_HEAD = struct.Struct("<QQQII")  # start / end time, size, CRC, compression length
FOOTER = struct.Struct("<BQQQI")  # opcode, length (20), summary start, summary offsets, CRC
U16, U32, U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT, OP_STATISTICS = 7, 8, 9, 0x0B
# What the data section may hold (the summary's own records come after Data End).
DATA_OPS = frozenset({OP_HEADER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK,
                      OP_MESSAGE_INDEX, OP_ATTACHMENT, OP_METADATA, OP_DATA_END,
                      OP_FOOTER})
CHUNK_OPS = frozenset({OP_SCHEMA, OP_CHANNEL, OP_MESSAGE})  # a chunk holds only these
MAX_CHUNK = 2**30  # a larger "uncompressed size" is a damaged header, not a chunk
MAX_COMPRESSION = 16  # '', 'lz4', 'zstd'


class CorruptError(Exception):
    """A record that does not parse (or fails its CRC)."""


class TruncatedError(CorruptError):
    """A record that runs past the end of the file (or section)."""


class BadChunkError(CorruptError):
    """A chunk whose header is consistent but whose content is damaged: exactly it is lost."""


def u32(data: bytes, p: int) -> int:
    return int(U32.unpack_from(data, p)[0])


def str_at(data: bytes, p: int, end: int) -> tuple[str, int]:
    n = u32(data, p)
    if p + 4 + n > end:
        raise CorruptError("string past its record")
    return data[p + 4:p + 4 + n].decode(), p + 4 + n


def map_at(data: bytes, p: int, end: int) -> tuple[dict[str, str], int]:
    n = u32(data, p)
    stop = p + 4 + n
    if stop > end:
        raise CorruptError("map past its record")
    p += 4
    out: dict[str, str] = {}
    while p < stop:
        key, p = str_at(data, p, stop)
        out[key], p = str_at(data, p, stop)
    return out, stop


def head(data: bytes, pos: int, end: int) -> tuple[int, int, int]:
    """(opcode, body start, body end) of the record at ``pos``."""
    if pos + 9 > end:
        raise TruncatedError("record header past the end")
    op, n = REC_HEAD.unpack_from(data, pos)
    if pos + 9 + n > end:
        raise TruncatedError(f"record of {n} bytes past the end")
    return int(op), pos + 9, pos + 9 + int(n)


def chunk_header(data: bytes, a: int, b: int) -> tuple[int, int, str, int]:
    """(uncompressed size, CRC, compression, compressed data start) of a chunk body [a, b);
    ``CorruptError`` unless every field is consistent with the record's length."""
    if b - a < CHUNK_HEAD.size + 8:
        raise CorruptError("chunk too short")
    _t0, _t1, size, crc, clen = CHUNK_HEAD.unpack_from(data, a)
    p = a + CHUNK_HEAD.size
    if clen > MAX_COMPRESSION or size > MAX_CHUNK or p + clen + 8 > b:
        raise CorruptError("chunk header out of range")
    try:
        compression = data[p:p + clen].decode()
    except UnicodeDecodeError:
        raise CorruptError("chunk compression name") from None
    (csize,) = U64.unpack_from(data, p + clen)
    if compression not in DECOMPRESSORS or p + clen + 8 + csize != b:
        raise CorruptError("chunk sizes inconsistent")
    return int(size), int(crc), compression, p + clen + 8
