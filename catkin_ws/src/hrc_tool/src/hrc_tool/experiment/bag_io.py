"""Reading ROS 1 bags without ROS (``rosbags``), with the message types the bag itself defines, and a
sequential fallback for bags whose index is missing (a recorder killed before it closed the file) or
whose end is cut off: what is readable is still read, and the problems are listed, never hidden.

``read_topics(path, topics)`` -> ``BagData``: per topic, (receive time s, message) in time order.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hrc_common.errors import HrcError

MAGIC = b"#ROSBAG V2.0\n"
OP_MSG, OP_BAG_HEADER, OP_INDEX, OP_CHUNK, OP_CHUNK_INFO, OP_CONNECTION = 0x02, 0x03, 0x04, 0x05, 0x06, 0x07


class BagError(HrcError):
    """The bag cannot be used (names the file and what is wrong or missing)."""


@dataclass
class BagData:
    path: Path
    messages: dict[str, list[tuple[float, Any]]]        # topic -> [(receive time s, message)], time order
    types: dict[str, str]                               # every topic in the bag -> its message type
    problems: list[str] = field(default_factory=list)   # what could not be read, and why
    indexed: bool = True
    publishers: dict[str, set[str]] = field(default_factory=dict)   # topic -> caller ids of its publishers

    @property
    def start_s(self) -> float:
        times = [rows[0][0] for rows in self.messages.values() if rows]
        return min(times) if times else 0.0

    @property
    def end_s(self) -> float:
        times = [rows[-1][0] for rows in self.messages.values() if rows]
        return max(times) if times else 0.0


def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS1_NOETIC)


def _ros2_name(msgtype: str) -> str:
    """rosbags' type names: ROS 1's ``pkg/Type`` is ``pkg/msg/Type``."""
    parts = msgtype.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else msgtype


class _DecodeErrors:
    """Messages that cannot be decoded, counted per topic (one problem line per topic, not per message)."""

    def __init__(self) -> None:
        self.first: dict[str, tuple[float, str, str]] = {}
        self.count: dict[str, int] = {}

    def add(self, topic: str, t_s: float, msgtype: str, exc: Exception) -> None:
        self.first.setdefault(topic, (t_s, msgtype, f"{type(exc).__name__}: {exc}"))
        self.count[topic] = self.count.get(topic, 0) + 1

    def problems(self) -> list[str]:
        return [f"{topic}: {self.count[topic]} messages cannot be decoded as {msgtype} (first at {t:.3f} s: {why}); skipped"
                for topic, (t, msgtype, why) in self.first.items()]


def _register(store: Any, msgtype: str, msgdef: str, problems: list[str]) -> bool:
    """Make ``msgtype`` known from the definition the bag carries; False (and a problem) if impossible."""
    from rosbags.typesys import get_types_from_msg
    if msgtype in store.types:
        return True
    try:
        store.register(get_types_from_msg(msgdef, msgtype))
        return True
    except Exception as exc:   # rosbags raises several types for bad definitions
        problems.append(f"message type {msgtype}: its definition in the bag cannot be parsed ({exc}); its topics are skipped")
        return False


def stamp_sec(stamp: Any) -> float:
    """Seconds of a rosbags stamp exactly as rospy's ``Time.to_sec`` computes them (``secs + nsecs / 1e9``): ``* 1e-9``
    differs in the last bit, and a sample then falls on the other side of a window edge (row6 bag: 12 beliefs
    off by up to 0.18 until this matched)."""
    return float(stamp.sec) + float(stamp.nanosec) / 1e9


def read_topics(path: str | Path, topics: Iterable[str]) -> BagData:
    """The messages of ``topics`` (absent ones are simply not in the result: check ``types``)."""
    path = Path(path)
    if not path.is_file():
        raise BagError(f"{path}: no such file")
    with open(path, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise BagError(f"{path}: not a ROS 1 bag (v2.0): the file does not start with {MAGIC!r}")
    wanted = set(topics)
    from rosbags.rosbag1 import Reader, ReaderError
    try:
        reader = Reader(path)
        reader.open()
    except ReaderError as exc:
        data = _scan(path, wanted)
        data.problems.insert(0, f"{path.name}: {exc}; read sequentially instead (`rosbag reindex` repairs the file)")
        data.indexed = False
        return data
    store, bad = _typestore(), _DecodeErrors()
    problems: list[str] = []
    messages: dict[str, list[tuple[float, Any]]] = {}
    try:
        types = {c.topic: c.msgtype.replace("/msg/", "/") for c in reader.connections}
        publishers: dict[str, set[str]] = {}
        for c in reader.connections:
            publishers.setdefault(c.topic, set()).add(str(getattr(c.ext, "callerid", "") or ""))
        conns = [c for c in reader.connections if c.topic in wanted
                 and _register(store, c.msgtype, c.msgdef.data, problems)]
        for conn, t_ns, raw in reader.messages(connections=conns):
            try:
                msg = store.deserialize_ros1(raw, conn.msgtype)
            except Exception as exc:
                bad.add(conn.topic, t_ns / 1e9, conn.msgtype, exc)
                continue
            messages.setdefault(conn.topic, []).append((t_ns / 1e9, msg))
    finally:
        reader.close()
    return BagData(path, messages, types, problems + bad.problems(), publishers=publishers)


# --- the sequential fallback ------------------------------------------------------------------


def _fields(header: bytes) -> dict[str, bytes]:
    out, i = {}, 0
    while i + 4 <= len(header):
        (n,) = struct.unpack_from("<I", header, i)
        i += 4
        name, _, value = header[i:i + n].partition(b"=")
        out[name.decode("ascii", "replace")] = value
        i += n
    return out


def _records(buf: bytes, offset: int = 0) -> Iterable[tuple[dict[str, bytes], bytes, int]]:
    """(header fields, data, end offset) of each complete record in ``buf`` from ``offset``; stops at a cut."""
    i = offset
    while i + 4 <= len(buf):
        (hlen,) = struct.unpack_from("<I", buf, i)
        if i + 4 + hlen + 4 > len(buf):
            return
        header = buf[i + 4:i + 4 + hlen]
        (dlen,) = struct.unpack_from("<I", buf, i + 4 + hlen)
        start = i + 8 + hlen
        if start + dlen > len(buf):
            return
        yield _fields(header), buf[start:start + dlen], start + dlen
        i = start + dlen


def _decompress(kind: bytes, data: bytes, size: int) -> bytes:
    if kind == b"none":
        return data
    if kind == b"lz4":
        import lz4.frame
        return bytes(lz4.frame.decompress(data))
    if kind == b"bz2":
        import bz2
        return bz2.decompress(data)
    raise ValueError(f"unknown chunk compression {kind!r}")


def _scan(path: Path, wanted: set[str]) -> BagData:
    buf = path.read_bytes()
    store, bad = _typestore(), _DecodeErrors()
    problems: list[str] = []
    conns: dict[int, tuple[str, str]] = {}    # conn id -> (topic, type) of decodable wanted connections
    types: dict[str, str] = {}
    publishers: dict[str, set[str]] = {}
    messages: dict[str, list[tuple[float, Any]]] = {}
    end = len(MAGIC)

    def take(fields: dict[str, bytes], data: bytes) -> None:
        op = fields.get("op", b"\xff")[0]
        if op == OP_CONNECTION:
            conn = struct.unpack("<I", fields["conn"])[0]
            info = _fields(data)
            topic, msgtype = fields["topic"].decode(), _ros2_name(info.get("type", b"").decode())
            types[topic] = msgtype.replace("/msg/", "/")
            publishers.setdefault(topic, set()).add(info.get("callerid", b"").decode())
            if topic in wanted and conn not in conns and _register(store, msgtype, info.get("message_definition", b"").decode(),
                                                                    problems):
                conns[conn] = (topic, msgtype)
        elif op == OP_MSG:
            conn = struct.unpack("<I", fields["conn"])[0]
            if conn in conns:
                sec, nsec = struct.unpack("<II", fields["time"])
                topic, msgtype = conns[conn]
                try:
                    messages.setdefault(topic, []).append((sec + nsec / 1e9, store.deserialize_ros1(data, msgtype)))
                except Exception as exc:
                    bad.add(topic, sec + nsec / 1e9, msgtype, exc)

    for fields, data, end in _records(buf, len(MAGIC)):
        op = fields.get("op", b"\xff")[0]
        if op == OP_CHUNK:
            try:
                inner = _decompress(fields.get("compression", b"none"), data, struct.unpack("<I", fields["size"])[0])
            except Exception as exc:
                problems.append(f"a chunk at byte {end - len(data)} cannot be decompressed ({exc}); skipped")
                continue
            for f2, d2, _ in _records(inner):
                take(f2, d2)
        else:
            take(fields, data)
    if end < len(buf):
        problems.append(f"the file is cut off: {len(buf) - end} bytes at its end are an incomplete record (ignored)")
    for rows in messages.values():
        rows.sort(key=lambda r: r[0])
    return BagData(path, messages, types, problems + bad.problems(), indexed=False, publishers=publishers)
