"""The messages of an indexed, uncompressed MCAP file per channel, read with numpy: the message
records a chunk's message indexes list, checked to tile the chunk with the records between
them (walked one by one: schemas, channels, messages no index lists), so the records are
those a walk through the chunk finds; no per-message objects. The order is rosbags' (its reader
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
OP_FOOTER, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 0x02, 0x04, 0x05, 0x06, 0x07, 0x08
MESSAGE_HEADER = 22        # channel id u16, sequence u32, log time u64, publish time u64


class Unsupported(Exception):
    """The file is not one this reader handles (the caller falls back to rosbags)."""


def _string(buf, pos: int) -> tuple[str, int]:
    n = _U32.unpack_from(buf, pos)[0]
    return bytes(buf[pos + 4:pos + 4 + n]).decode(), pos + 4 + n


def _summary(data: bytes) -> tuple[dict[int, str], list[tuple[int, int, int, list[int]]]]:
    """({channel id: topic}, [(chunk offset, message start ns, message end ns, message index
    record offsets)] by offset)."""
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
            nbytes = _U32.unpack_from(data, body + 32)[0]
            index = struct.unpack_from(f"<{'HQ' * (nbytes // 10)}", data, body + 36) if nbytes % 10 == 0 else None
            if index is None:
                raise Unsupported("malformed message index offsets")
            chunks.append((offset, start, end, list(index[1::2])))
        pos = body + n
    if pos != foot:
        raise Unsupported("summary records do not end at the footer")
    return channels, sorted(chunks)


def _u64(raw: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The little-endian uint64 at each byte position `at` of raw (uint8)."""
    return raw[at[:, None] + np.arange(8)].copy().view("<u8").ravel()


def _indexed(data: bytes, records: int, index_offsets: list[int]) -> np.ndarray:
    """File positions of the message records the chunk's message index records list, sorted."""
    found = []
    for off in index_offsets:
        if data[off] != OP_MESSAGE_INDEX:
            raise Unsupported("message index offset points at no message index")
        nbytes = _U32.unpack_from(data, off + 11)[0]
        if nbytes % 16 or off + 15 + nbytes > len(data):
            raise Unsupported("malformed message index")
        found.append(np.frombuffer(data, "<u8", count=nbytes // 8, offset=off + 15)[1::2])
    at = np.sort(np.concatenate(found)) if found else np.zeros(0, np.uint64)
    return records + at.astype(np.int64)


def _chunk_messages(data: bytes, raw: np.ndarray, offset: int, start: int, end: int, index_offsets: list[int]):
    """(channel ids, log times, data starts, data ends) of one chunk's messages (positions in
    `data`, in record order), those with start <= log time <= end (the chunk index's range, as
    rosbags keeps)."""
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
    at = _indexed(data, pos, index_offsets)
    if len(at) and (at[0] < pos or at[-1] + 9 > stop or np.any(np.diff(at) == 0)):
        raise Unsupported("message index outside its chunk")
    if np.any(raw[at] != OP_MESSAGE):
        raise Unsupported("message index points at no message")
    ends = at + 9 + _u64(raw, at + 1).astype(np.int64)
    # the records between the indexed ones (and before and after them), walked
    extra = []
    unpack = _U64.unpack_from
    gap_from, gap_to = np.concatenate([[pos], ends]), np.concatenate([at, [stop]])
    for a, b in zip(*(x[gap_from != gap_to].tolist() for x in (gap_from, gap_to))):
        while a < b:
            if data[a] == OP_MESSAGE:
                extra.append(a)
            a += 9 + unpack(data, a + 1)[0]
        if a != b:
            raise Unsupported("chunk records do not add up")
    if extra:
        at = np.sort(np.concatenate([at, np.array(extra, dtype=np.int64)]))
    n = _u64(raw, at + 1).astype(np.int64)
    if np.any(n < MESSAGE_HEADER):
        raise Unsupported("message record shorter than its header")
    channel = raw[(at + 9)[:, None] + np.arange(2)].copy().view("<u2").ravel()
    t = _u64(raw, at + 15)
    if np.any(t >= 2**63):
        raise Unsupported("log time beyond int64")
    keep = (t >= start) & (t <= end)
    return channel[keep], t[keep].astype(np.int64), (at + 9 + MESSAGE_HEADER)[keep], (at + 9 + n)[keep]


def read_columns(path: Path, topics: set[str]) -> dict[str, tuple[list[int], list[bytes]]]:
    """{topic: (log times ns, CDR payloads)} of `topics` in the file at `path`, each in
    rosbags' order (Unsupported: read it with rosbags)."""
    data = Path(path).read_bytes()
    channels, chunks = _summary(data)
    raw = np.frombuffer(data, dtype=np.uint8)
    parts = [_chunk_messages(data, raw, *c) for c in chunks]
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
