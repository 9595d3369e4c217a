"""The messages of an indexed, uncompressed MCAP file per channel, read with numpy: one pass
over each chunk's record headers, no per-message objects. The order is rosbags' (its reader
merges the chunks by log time, a tie going to the earlier chunk, and keeps a chunk's own order
for equal times): a stable sort by log time of the chunks' messages in file order. Anything
else (compressed chunks, no summary, a checksum or a record that does not add up) raises
Unsupported and the caller reads the file with rosbags."""
from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

MAGIC = b"\x89MCAP0\r\n"
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
OP_FOOTER, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_CHUNK_INDEX = 0x02, 0x04, 0x05, 0x06, 0x08
MESSAGE_HEADER = 22        # channel id u16, sequence u32, log time u64, publish time u64


class Unsupported(Exception):
    """The file is not one this reader handles (the caller falls back to rosbags)."""


def _string(buf, pos: int) -> tuple[str, int]:
    n = _U32.unpack_from(buf, pos)[0]
    return bytes(buf[pos + 4:pos + 4 + n]).decode(), pos + 4 + n


def _summary(data: bytes) -> tuple[dict[int, str], list[tuple[int, int, int]]]:
    """({channel id: topic}, [(chunk offset, message start ns, message end ns)] by offset)."""
    if len(data) < 8 + 9 + 20 + 8 or data[:8] != MAGIC or data[-8:] != MAGIC:
        raise Unsupported("no MCAP magic at both ends")
    foot = len(data) - 8 - 29
    if data[foot] != OP_FOOTER:
        raise Unsupported("no footer")
    pos = _U64.unpack_from(data, foot + 9)[0]
    if not 8 < pos <= foot:
        raise Unsupported("no summary section")
    channels, chunks = {}, []
    while pos < foot:
        op, n = data[pos], _U64.unpack_from(data, pos + 1)[0]
        body = pos + 9
        if op == OP_CHANNEL:
            channels[_U16.unpack_from(data, body)[0]] = _string(data, body + 4)[0]
        elif op == OP_CHUNK_INDEX:
            start, end, offset = struct.unpack_from("<QQQ", data, body)
            chunks.append((offset, start, end))
        pos = body + n
    if pos != foot:
        raise Unsupported("summary records do not end at the footer")
    return channels, sorted(chunks)


def _chunk_messages(data: bytes, offset: int, start: int, end: int):
    """(channel ids, log times, data starts, data ends) of one chunk's messages (positions in
    `data`), those with start <= log time <= end (the chunk index's range, as rosbags keeps)."""
    if data[offset] != OP_CHUNK:
        raise Unsupported("chunk index points at no chunk")
    size, crc = _U64.unpack_from(data, offset + 25)[0], _U32.unpack_from(data, offset + 33)[0]
    compression, pos = _string(data, offset + 37)
    if compression:
        raise Unsupported(f"compressed chunk ({compression})")
    length = _U64.unpack_from(data, pos)[0]
    pos += 8
    stop = pos + length
    if length != size or stop > len(data):
        raise Unsupported("chunk size does not add up")
    if crc and zlib.crc32(memoryview(data)[pos:stop]) != crc:
        raise Unsupported("chunk checksum mismatch")
    heads = []
    unpack = _U64.unpack_from
    while pos < stop:
        op, n = data[pos], unpack(data, pos + 1)[0]
        if op == OP_MESSAGE:
            heads.append((pos, n))
        pos += 9 + n
    if pos != stop:
        raise Unsupported("chunk records do not add up")
    if not heads:
        return (np.zeros(0, np.uint16), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64))
    at, n = np.array(heads, dtype=np.int64).T
    if np.any(n < MESSAGE_HEADER):
        raise Unsupported("message record shorter than its header")
    raw = np.frombuffer(data, dtype=np.uint8)
    channel = raw[(at + 9)[:, None] + np.arange(2)].copy().view("<u2").ravel()
    t = raw[(at + 15)[:, None] + np.arange(8)].copy().view("<u8").ravel()
    keep = (t >= start) & (t <= end)
    return channel[keep], t[keep].astype(np.int64), (at + 9 + MESSAGE_HEADER)[keep], (at + 9 + n)[keep]


def read_columns(path: Path, topics: set[str]) -> dict[str, tuple[list[int], list[bytes]]]:
    """{topic: (log times ns, CDR payloads)} of `topics` in the file at `path`, each in
    rosbags' order (Unsupported: read it with rosbags)."""
    data = Path(path).read_bytes()
    channels, chunks = _summary(data)
    parts = [_chunk_messages(data, *c) for c in chunks]
    channel, t, lo, hi = (np.concatenate([p[i] for p in parts]) if parts else np.zeros(0, np.int64)
                          for i in range(4))
    order = np.argsort(t, kind="stable")
    channel, t, lo, hi = channel[order], t[order], lo[order], hi[order]
    out = {}
    for topic in topics:
        ids = [c for c, name in channels.items() if name == topic]
        sel = np.flatnonzero(np.isin(channel, ids))
        out[topic] = (t[sel].tolist(), [data[a:b] for a, b in zip(lo[sel].tolist(), hi[sel].tolist())])
    return out
