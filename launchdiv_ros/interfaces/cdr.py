"""The state stream's fast path: serialized sensor_msgs/JointState read and written in place.

At 10,000 messages/s of 100 stations a full (de)serialization is the whole CPU budget of a node:
rclpy builds or converts a hundred name strings per message. Within a run every sample has the
same frame_id, the same names and three arrays of the same length, so only the stamp and the
doubles change. One walk of the CDR layout (:func:`walk`) finds where everything is; the encoder
(:class:`StateEncoder`), the one-shot parser (:func:`parse_state_cdr`) and the stream parser
(:class:`StateParser`) all use it.

CDR as on the wire and in a bag: a 4-byte encapsulation header (byte 1 odd: little endian;
XCDR1 aligns float64 to 8 bytes, XCDR2 to 4), then the body; offsets below are in the body
unless said otherwise. Units: s (stamp), m, m/s, rad.
"""

from __future__ import annotations

import math
import struct
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from launchdiv_ros.interfaces import topics
from launchdiv_ros.interfaces._common import FloatArray, MalformedMessageError, _add_reduce

_NATIVE = "<" if sys.byteorder == "little" else ">"
# A run id is <sweep id>/runNNN, the sweep id sweepNN_HHMMSS_<32 hex>: far below this, bytes.
MAX_RUN_ID_BYTES = 256
_HEAD = 4  # the encapsulation header in front of the body


@dataclass(frozen=True)
class Layout:
    """Where the fields of one serialized JointState are. ``endian`` ``<`` or ``>``;
    ``frame_id`` (start, end) of its characters in the body; ``names_end`` the body offset after
    the last name; ``arrays`` ((length field offset, first double offset, count) × 3: position,
    velocity, effort) in the body."""

    endian: str
    frame_id: tuple[int, int]
    name_count: int
    names_end: int
    arrays: tuple[tuple[int, int, int], ...]


def walk(data: bytes | bytearray | memoryview) -> Layout:
    """The layout of a serialized JointState; MalformedMessageError when it is truncated or
    inconsistent (a frame id longer than MAX_RUN_ID_BYTES included)."""
    view = memoryview(data)
    size = len(view) - _HEAD
    if size < 8 or view[0] != 0:
        raise MalformedMessageError(f"{topics.STATE}: not a CDR buffer ({len(view)} bytes)")
    kind = view[1]
    endian = "<" if kind & 1 else ">"
    wide = 8 if kind in (0, 1) else 4  # alignment of 8-byte primitives
    body = view[_HEAD:]
    u32 = struct.Struct(endian + "I").unpack_from
    try:
        length = u32(body, 8)[0]
        pos = 12 + length
        if length < 1 or pos > size:
            raise MalformedMessageError(f"{topics.STATE}: frame_id length {length} out of buffer")
        if length > MAX_RUN_ID_BYTES + 1:
            raise MalformedMessageError(f"{topics.STATE}: frame_id of {length - 1} bytes: a run "
                                        f"id has at most {MAX_RUN_ID_BYTES}")
        frame_id = (12, pos - 1)
        pos = (pos + 3) & ~3
        count = u32(body, pos)[0]
        pos = _skip_strings(body, pos + 4, count, endian, size)
        names_end = pos
        arrays = []
        for _ in range(3):
            pos = (pos + 3) & ~3
            n = u32(body, pos)[0]
            length_at = pos
            pos += 4
            if n:
                pos = (pos + wide - 1) & ~(wide - 1)
            if pos + 8 * n > size:
                raise MalformedMessageError(f"{topics.STATE}: array of {n} doubles out of buffer")
            arrays.append((length_at, pos, n))
            pos += 8 * n
    except struct.error as err:
        raise MalformedMessageError(f"{topics.STATE}: truncated CDR buffer ({err})") from None
    return Layout(endian, frame_id, int(count), names_end, tuple(arrays))


def _skip_strings(body: memoryview, pos: int, count: int, endian: str, size: int) -> int:
    """Position after ``count`` CDR strings from ``pos``. Station names share one length, so
    their length prefixes sit at a fixed stride: one strided read checks them all (native
    byte order only); otherwise walk the strings one by one."""
    u32 = struct.Struct(endian + "I").unpack_from
    if count == 0:
        return pos
    first = u32(body, pos)[0]
    stride = (4 + first + 3) & ~3
    end = pos + count * stride
    if endian == _NATIVE and end <= size:
        prefixes = body[pos:end].cast("I")[:: stride // 4]
        if prefixes.tolist().count(first) == count:
            return end - stride + 4 + first
    for _ in range(count):
        pos = (pos + 3) & ~3
        pos += 4 + u32(body, pos)[0]
    return pos


class StateEncoder:
    """Serialized STATE messages of one run, written into a CDR template (publish as bytes).

    The run's frame_id and station names are serialized once (by rclpy's own serializer, so the
    bytes are exactly those of :func:`launchdiv_ros.interfaces.state.state_to_message`); each
    sample only writes the stamp and the three float64 arrays in place.
    """

    def __init__(self, run_id: str, names: list[str]) -> None:
        from rclpy.serialization import serialize_message

        from launchdiv_ros.interfaces.state import state_to_message

        n = len(names)
        zeros = np.zeros(n)
        template = serialize_message(state_to_message(run_id, 0.0, zeros, zeros, zeros, names))
        # Padded to whole 4-byte units, as DDS delivers it: the bytes published are the bytes
        # every reader gets (and digests, interfaces.auth).
        template += b"\0" * (-len(template) % 4)
        self._buffer = bytearray(template)
        layout = walk(template)
        body = memoryview(self._buffer)[_HEAD:]
        self._views = [np.frombuffer(body, dtype=layout.endian + "f8", count=count, offset=at)
                       for _, at, count in layout.arrays]
        self._stamp = struct.Struct(layout.endian + "iI")
        self.station_count = n

    def encode(self, t: float, deflection: Any, velocity: Any, local_incidence: Any,
               start_ns: int = 0) -> bytes:
        """The serialized JointState of one sample (t s since the gust, y m, ẏ m/s, α rad per
        station), stamped ``start_ns`` (the run's start stamp, ns) + t."""
        # time_to_stamp inlined (same rounding): a call less on a 10 kHz path
        total = start_ns + round(float(t) * 1e9)
        self._stamp.pack_into(self._buffer, _HEAD, total // 1_000_000_000, total % 1_000_000_000)
        position, speed, effort = self._views
        position[:] = deflection
        speed[:] = velocity
        effort[:] = local_incidence
        return bytes(self._buffer)


@dataclass(frozen=True, eq=False)
class RawState:
    """The fields of a serialized JointState the monitor needs: run_id, stamp (``t`` s and
    ``stamp_ns`` exact), the number of names, the effort α_j (rad), without building the Python
    message. The time since the gust is RunInfo.time_of(stamp_ns)."""

    run_id: str
    t: float
    name_count: int
    local_incidence: FloatArray
    stamp_ns: int = 0


def _raw_state(data: bytes | memoryview, layout: Layout) -> RawState:
    body = memoryview(data)[_HEAD:]
    sec, nanosec = struct.unpack_from(layout.endian + "iI", body, 0)
    start, end = layout.frame_id
    try:
        run_id = bytes(body[start:end]).decode("utf-8")
    except UnicodeDecodeError:
        raise MalformedMessageError(f"{topics.STATE}: frame_id is not UTF-8") from None
    _, offset, n = layout.arrays[2]
    effort = np.frombuffer(body, dtype=layout.endian + "f8", count=n, offset=offset)
    return RawState(run_id, int(sec) + int(nanosec) * 1e-9, layout.name_count, effort,
                    int(sec) * 1_000_000_000 + int(nanosec))


def parse_state_cdr(data: bytes) -> RawState:
    """A serialized sensor_msgs/JointState -> RawState (effort mapped without a copy); 5-10 times
    cheaper than a full deserialization. MalformedMessageError on a truncated or inconsistent
    buffer."""
    return _raw_state(data, walk(data))


class StateParser:
    """:func:`parse_state_cdr` for a stream: the layout of the last message is remembered.

    A message of the same size whose encapsulation header, frame_id, names and three array
    lengths are byte for byte those of the last fully parsed one has the same layout: its stamp
    and effort are read at the remembered offsets (one C-level comparison of the fixed bytes
    instead of the walk; ~5 times cheaper at 100 stations). Anything else is walked in full, so a
    malformed or changed message is caught exactly as by parse_state_cdr.
    """

    def __init__(self) -> None:
        self._size = -1
        self._head = b""
        self._fixed = b""  # bytes 12 … end of the names (frame_id length, frame_id, names)
        # (offset, its 4 bytes) of the three array sizes; never matches before the first parse
        self._lengths: tuple[tuple[int, bytes], ...] = ((0, b"-"),) * 3
        self._run_id = ""
        self._name_count = 0
        self._stamp = struct.Struct("<iI")
        self._dtype = "<f8"
        self._effort = (0, 0)  # (byte offset in the buffer, count)
        self.reused = 0  # messages read with a remembered layout

    def parse(self, data: bytes) -> RawState:
        """The RawState of one serialized JointState (as parse_state_cdr)."""
        if (
            len(data) == self._size
            and data.startswith(self._head)
            and data.startswith(self._fixed, 12)
            and data.startswith(self._lengths[0][1], self._lengths[0][0])
            and data.startswith(self._lengths[1][1], self._lengths[1][0])
            and data.startswith(self._lengths[2][1], self._lengths[2][0])
        ):
            sec, nanosec = self._stamp.unpack_from(data, _HEAD)
            self.reused += 1
            offset, count = self._effort
            effort = np.frombuffer(data, dtype=self._dtype, count=count, offset=offset)
            return RawState(self._run_id, int(sec) + int(nanosec) * 1e-9, self._name_count,
                            effort, int(sec) * 1_000_000_000 + int(nanosec))
        layout = walk(data)
        state = _raw_state(data, layout)
        self._learn(bytes(data), layout, state)
        return state

    def _learn(self, data: bytes, layout: Layout, state: RawState) -> None:
        self._size = len(data)
        self._head = data[:_HEAD]
        self._fixed = data[12: _HEAD + layout.names_end]
        self._lengths = tuple((_HEAD + at, data[_HEAD + at: _HEAD + at + 4])
                              for at, _, _ in layout.arrays)
        self._run_id = state.run_id
        self._name_count = state.name_count
        self._stamp = struct.Struct(layout.endian + "iI")
        self._dtype = layout.endian + "f8"
        _, offset, count = layout.arrays[2]
        self._effort = (_HEAD + offset, count)


def raw_state_incidence(state: RawState) -> FloatArray:
    """α_j (rad) of a RawState, checked: one per station, every value finite."""
    alpha = state.local_incidence
    if alpha.size == 0 or (state.name_count and alpha.size != state.name_count):
        raise MalformedMessageError(
            f"{topics.STATE} effort has {alpha.size} values: must be one per station "
            f"({state.name_count})"
        )
    # One reduction instead of isfinite + all: a sum is finite only if every term is (for
    # incidences, whose sum cannot overflow).
    if not math.isfinite(_add_reduce(alpha)):
        raise MalformedMessageError(f"{topics.STATE} effort: every value must be finite")
    return alpha
