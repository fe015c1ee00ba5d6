"""PANODOCK_PERSONS encoding and multi-part frame reassembly (pure: no sockets, no clock reads).

One processed camera frame becomes one or more PANODOCK_PERSONS messages of up to ten persons
each; every frame is sent, also an empty one. Positions travel as signed decimetres (int8), which
covers +-12.7 m: farther persons saturate at that range with their bearing kept.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field

from panodock.dialect import MAX_PARTS, PERSONS_PER_PART, mavlink

POSITION_LIMIT_DM = 127
MAX_PERSONS = PERSONS_PER_PART * MAX_PARTS


@dataclass(frozen=True)
class PadPerson:
    """A person in the pad frame: metres north/east of the camera."""

    north: float
    east: float
    confidence: float = 1.0  # 0..1
    track_id: int = 0  # 1..255, 0 = untracked

    @property
    def distance(self) -> float:
        return math.hypot(self.north, self.east)


@dataclass(frozen=True)
class PersonsFrame:
    """All persons of one processed frame of one pad."""

    pad_id: int
    frame_seq: int
    time_boot_ms: int
    latency_ms: int
    persons: tuple[PadPerson, ...] = ()


def quantize_position(north: float, east: float) -> tuple[int, int]:
    """Decimetres as int8, saturating at +-12.7 m while keeping the bearing."""
    if not (math.isfinite(north) and math.isfinite(east)):
        raise ValueError(f"person position must be finite, got ({north}, {east})")
    n_dm, e_dm = north * 10.0, east * 10.0
    largest = max(abs(n_dm), abs(e_dm))
    if largest > POSITION_LIMIT_DM:
        scale = POSITION_LIMIT_DM / largest
        n_dm, e_dm = n_dm * scale, e_dm * scale
    return int(round(n_dm)), int(round(e_dm))


def encode_frame(frame: PersonsFrame) -> list[mavlink.MAVLink_panodock_persons_message]:
    """The PANODOCK_PERSONS messages (parts) that carry ``frame``; at least one, also when empty."""
    persons = frame.persons
    if len(persons) > MAX_PERSONS:
        raise ValueError(f"{len(persons)} persons in one frame; at most {MAX_PERSONS} fit")
    if not 0 <= frame.pad_id <= 255:
        raise ValueError(f"pad_id {frame.pad_id} outside 0..255")
    chunks = [persons[i:i + PERSONS_PER_PART] for i in range(0, len(persons), PERSONS_PER_PART)] or [()]
    messages = []
    for index, chunk in enumerate(chunks):
        north, east, conf, track = [0] * 10, [0] * 10, [0] * 10, [0] * 10
        for k, person in enumerate(chunk):
            north[k], east[k] = quantize_position(person.north, person.east)
            conf[k] = int(round(min(max(person.confidence, 0.0), 1.0) * 100))
            track[k] = int(person.track_id) & 0xFF
        messages.append(mavlink.MAVLink_panodock_persons_message(
            time_boot_ms=frame.time_boot_ms & 0xFFFFFFFF,
            frame_seq=frame.frame_seq & 0xFFFF,
            latency_ms=min(max(int(frame.latency_ms), 0), 0xFFFF),
            pad_id=frame.pad_id,
            count=len(persons),
            parts=(index << 4) | len(chunks),
            north_dm=north, east_dm=east, confidence=conf, track_id=track))
    return messages


def decode_part(msg) -> tuple[int, int, list[PadPerson]]:
    """(part_index, part_count, persons of this part) of one PANODOCK_PERSONS message.

    Raises ValueError when the part header is inconsistent.
    """
    index, count = msg.parts >> 4, msg.parts & 0x0F
    if count == 0 or index >= count:
        raise ValueError(f"bad parts field 0x{msg.parts:02x} (index {index}, count {count})")
    in_part = min(max(msg.count - index * PERSONS_PER_PART, 0), PERSONS_PER_PART)
    expected_parts = max(1, math.ceil(msg.count / PERSONS_PER_PART))
    if expected_parts != count:
        raise ValueError(f"count {msg.count} needs {expected_parts} parts, message says {count}")
    persons = [PadPerson(north=msg.north_dm[k] / 10.0, east=msg.east_dm[k] / 10.0,
                         confidence=msg.confidence[k] / 100.0, track_id=msg.track_id[k])
               for k in range(in_part)]
    return index, count, persons


@dataclass
class AssemblerStats:
    frames: int = 0
    parts: int = 0
    malformed: int = 0
    incomplete_dropped: int = 0
    duplicates: int = 0


@dataclass
class _Pending:
    first_seen: float
    part_count: int
    header: tuple[int, int, int, int]  # pad_id, frame_seq, time_boot_ms, count
    latency_ms: int
    parts: dict[int, list[PadPerson]] = field(default_factory=dict)


class FrameAssembler:
    """Reassembles PANODOCK_PERSONS parts into frames.

    A frame is emitted once all its parts have arrived; a frame whose parts do not all arrive
    within ``timeout_s`` of its first part is dropped and counted (never emitted half).
    """

    def __init__(self, *, timeout_s: float = 0.5) -> None:
        self._timeout_s = timeout_s
        self._pending: dict[tuple[int, int, int], _Pending] = {}
        self._completed: deque[tuple[int, int, int]] = deque(maxlen=64)
        self.stats = AssemblerStats()

    def add(self, msg, now: float) -> PersonsFrame | None:
        self._expire(now)
        try:
            index, count, persons = decode_part(msg)
        except ValueError:
            self.stats.malformed += 1
            return None
        self.stats.parts += 1
        key = (msg.pad_id, msg.frame_seq, msg.time_boot_ms)
        if key in self._completed:  # a part of a frame already emitted
            self.stats.duplicates += 1
            return None
        pending = self._pending.get(key)
        if pending is None:
            pending = _Pending(now, count, (msg.pad_id, msg.frame_seq, msg.time_boot_ms, msg.count),
                               msg.latency_ms)
            self._pending[key] = pending
        elif pending.part_count != count or pending.header[3] != msg.count:
            self.stats.malformed += 1
            return None
        if index in pending.parts:
            self.stats.duplicates += 1
            return None
        pending.parts[index] = persons
        pending.latency_ms = max(pending.latency_ms, msg.latency_ms)
        if len(pending.parts) < pending.part_count:
            return None
        del self._pending[key]
        self._completed.append(key)
        self.stats.frames += 1
        pad_id, frame_seq, time_boot_ms, _ = pending.header
        ordered = tuple(p for i in range(pending.part_count) for p in pending.parts[i])
        return PersonsFrame(pad_id, frame_seq, time_boot_ms, pending.latency_ms, ordered)

    def _expire(self, now: float) -> None:
        for key in [k for k, p in self._pending.items() if now - p.first_seen > self._timeout_s]:
            del self._pending[key]
            self.stats.incomplete_dropped += 1


def frame_sizes(persons_counts: Iterable[int], *, signed: bool = True) -> dict[int, int]:
    """Bytes on the wire for one frame of each given persons count (header + payload + CRC + sig)."""
    link = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    if signed:
        link.signing.secret_key = bytes(32)
        link.signing.sign_outgoing = True
    sizes = {}
    for n in persons_counts:
        frame = PersonsFrame(1, 1234, 123456, 40, tuple(
            PadPerson(north=-5.5 + 0.9 * k, east=4.0 - 0.7 * k, confidence=0.87, track_id=k + 1)
            for k in range(n)))
        sizes[n] = sum(len(m.pack(link)) for m in encode_frame(frame))
    return sizes
