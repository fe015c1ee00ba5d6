"""Fuzzing the pad link (hypothesis): datagrams into the signed link, PANODOCK_PERSONS multi-part
reassembly, the feed's judgement, and the signing/replay rules.

Seeds come from ``tests/fuzz_corpus/pad_link``; mutations flip, cut, splice and re-sign them. The
suite runs a short bounded search; ``PANODOCK_FUZZ_EXAMPLES=N`` runs N inputs per property (see
``tests/fuzz_corpus/README.md`` for the long run and its counts).
"""

from __future__ import annotations

import math
import os
import socket
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from air.pad_feed import PadFeed
from panodock.dialect import PERSONS_PER_PART, mavlink
from panodock.link import MavLink
from panodock.persons_codec import FrameAssembler, PadPerson, PersonsFrame, encode_frame, quantize_position
from panodock.signing import SigningConfig

LONG_RUN = "PANODOCK_FUZZ_EXAMPLES" in os.environ  # the long run explores at random; the suite repeats itself
EXAMPLES = int(os.environ.get("PANODOCK_FUZZ_EXAMPLES", "100"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=not LONG_RUN, database=None,
                suppress_health_check=[HealthCheck.too_slow])
CORPUS = Path(__file__).with_name("fuzz_corpus") / "pad_link"
KEY = bytes(range(32))
EPOCH_2015 = 1420070400.0
SEEDS = [bytes.fromhex(p.read_text().strip()) for p in sorted(CORPUS.glob("*.hex"))]
_plain_parser = mavlink.MAVLink(None)
_plain_parser.robust_parsing = True


def _now_stamp() -> int:
    return int((time.time() - EPOCH_2015) * 100_000)


class _Resigner:
    """Re-signs seed frames with the test key and ever-increasing fresh timestamps."""

    def __init__(self) -> None:
        self.mav = mavlink.MAVLink(None, srcSystem=200, srcComponent=100)
        self.mav.signing.secret_key = KEY
        self.mav.signing.sign_outgoing = True

    def __call__(self, frame: bytes) -> bytes:
        msgs = [m for m in (_plain_parser.parse_buffer(frame) or []) if m.get_type() != "BAD_DATA"]
        _plain_parser.buf, _plain_parser.buf_index = bytearray(), 0
        if not msgs:
            return frame
        self.mav.signing.timestamp = max(self.mav.signing.timestamp, _now_stamp())
        return b"".join(m.pack(self.mav, force_mavlink1=False) for m in msgs)


_resign = _Resigner()


def _flip(args: tuple[bytes, list[tuple[int, int]]]) -> bytes:
    data, flips = args
    buf = bytearray(data)
    for pos, xor in flips:
        if buf:
            buf[pos % len(buf)] ^= xor or 1
    return bytes(buf)


def datagrams() -> st.SearchStrategy[bytes]:
    seed = st.sampled_from(SEEDS)
    fresh = seed.map(_resign)
    base = st.one_of(seed, fresh)
    return st.one_of(
        st.binary(max_size=300),
        base,
        st.tuples(base, st.lists(st.tuples(st.integers(0, 400), st.integers(0, 255)),
                                 min_size=1, max_size=4)).map(_flip),
        st.tuples(base, st.integers(0, 300)).map(lambda a: a[0][:a[1]]),
        st.tuples(base, st.binary(min_size=1, max_size=8), st.integers(0, 300)).map(
            lambda a: a[0][:a[2]] + a[1] + a[0][a[2]:]),
        st.lists(base, min_size=2, max_size=3).map(b"".join),
    )


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def signed_rx():
    port = _free_port()
    rx = MavLink(f"udpin:127.0.0.1:{port}", source_system=1, source_component=191, signing=SigningConfig(KEY))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    feed = PadFeed(rx, feed_timeout_s=0.5, pad_id=1)
    feed.pad_position = (0.0, 0.0, 0.0)
    yield rx, tx, port, feed
    tx.close()
    rx.close()


def _deliver(rx: MavLink, tx: socket.socket, port: int, payloads: list[bytes]) -> list:
    got = []
    for data in payloads:
        tx.sendto(data, ("127.0.0.1", port))
    for _ in range(3):  # loopback delivers at once; poll a few times for the kernel's queue
        got.extend(rx.poll())
    return got


def test_the_corpus_holds_what_its_names_say():
    kinds = {}
    for path in sorted(CORPUS.glob("*.hex")):
        msgs = _plain_parser.parse_buffer(bytes.fromhex(path.read_text().strip())) or []
        _plain_parser.buf, _plain_parser.buf_index = bytearray(), 0
        kinds[path.stem] = [m.get_type() for m in msgs]
    assert kinds["persons_11_part1"] == ["PANODOCK_PERSONS"]
    assert kinds["two_frames_one_datagram"] == ["PANODOCK_PERSONS", "PANODOCK_PAD_STATUS"]
    assert kinds["pad_status_bad_crc"] == ["BAD_DATA"]
    assert len(SEEDS) >= 15


@FUZZ
@given(st.lists(datagrams(), min_size=1, max_size=4))
def test_no_datagram_crashes_the_signed_link_or_gets_unsigned_data_through(signed_rx, payloads):
    rx, tx, port, feed = signed_rx
    before = rx.stats.received
    got = _deliver(rx, tx, port, payloads)
    assert rx.stats.received - before == len(got)
    now = time.monotonic()
    for msg in got:
        assert msg.get_signed() or msg.get_type() == "RADIO_STATUS"  # the only id allowed unsigned
        feed.handle(msg, now)
    snap = feed.snapshot(now)
    assert snap.known in (True, False)
    if snap.known:
        assert all(math.isfinite(p.north) and math.isfinite(p.east) for p in snap.persons)


def _persons_message(fields: dict) -> mavlink.MAVLink_panodock_persons_message:
    return mavlink.MAVLink_panodock_persons_message(**fields)


int8s = st.lists(st.integers(-128, 127), min_size=10, max_size=10)
persons_messages = st.fixed_dictionaries({
    "time_boot_ms": st.sampled_from([0, 1000, 2**32 - 1]),
    "frame_seq": st.integers(0, 3),
    "latency_ms": st.integers(0, 2**16 - 1),
    "pad_id": st.integers(0, 2),
    "count": st.one_of(st.integers(0, 25), st.integers(0, 255)),
    "parts": st.one_of(st.integers(0, 255),
                       st.tuples(st.integers(0, 2), st.integers(0, 3)).map(lambda a: a[0] << 4 | a[1])),
    "north_dm": int8s, "east_dm": int8s,
    "confidence": st.lists(st.integers(0, 255), min_size=10, max_size=10),
    "track_id": st.lists(st.integers(0, 255), min_size=10, max_size=10),
}).map(_persons_message)


@FUZZ
@given(st.lists(st.tuples(persons_messages, st.floats(0.0, 0.3, allow_subnormal=False)), max_size=40))
def test_reassembly_never_raises_and_never_emits_half_a_frame(arrivals):
    assembler = FrameAssembler(timeout_s=0.5)
    now, emitted = 0.0, 0
    for msg, dt in arrivals:
        now += dt
        frame = assembler.add(msg, now)
        if frame is None:
            continue
        emitted += 1
        assert len(frame.persons) == msg.count  # every part of the frame, nothing more
        assert msg.count <= PERSONS_PER_PART * (msg.parts & 0x0F)
        assert all(-12.8 <= p.north <= 12.7 and -12.8 <= p.east <= 12.7 for p in frame.persons)
    s = assembler.stats
    assert s.frames == emitted
    assert s.parts + s.malformed == len(arrivals)


coords = st.floats(-30.0, 30.0, allow_nan=False, allow_subnormal=False)
frames = st.builds(
    lambda seq, persons: PersonsFrame(1, seq, 1000 + seq, 40, tuple(persons)),
    st.integers(0, 2**16 - 1),
    st.lists(st.builds(PadPerson, coords, coords, st.floats(0.0, 1.0, allow_subnormal=False), st.integers(0, 255)), max_size=150))


@FUZZ
@given(st.lists(frames, min_size=1, max_size=3, unique_by=lambda f: f.frame_seq), st.randoms(use_true_random=False))
def test_parts_in_any_order_with_duplicates_give_every_frame_whole(sent, rnd):
    """A duplicate part that comes after its frame was emitted starts that frame again (the
    signed link's replay check drops such duplicates before they get here)."""
    parts = [m for f in sent for m in encode_frame(f)]
    parts += rnd.sample(parts, k=min(len(parts), 3))  # duplicates
    rnd.shuffle(parts)
    assembler = FrameAssembler(timeout_s=0.5)
    got = [f for f in (assembler.add(m, 0.0) for m in parts) if f is not None]
    assert {f.frame_seq for f in got} == {f.frame_seq for f in sent}
    for frame in got:
        original = next(f for f in sent if f.frame_seq == frame.frame_seq)
        expected = [quantize_position(p.north, p.east) for p in original.persons]
        assert [(round(p.north * 10), round(p.east * 10)) for p in frame.persons] == expected


STREAM_KEYS = st.sampled_from([(200, 100), (201, 100)])


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(["right", "wrong", "unsigned"]), STREAM_KEYS,
                          st.sampled_from([-10_000_000, -1, 0, 1, 50, 10**12])), min_size=1, max_size=8))
def test_signing_accepts_exactly_the_right_key_with_rising_timestamps(steps):
    """Model check: a frame passes iff it carries the right key and a timestamp above every
    earlier accepted one of its stream; forged frames (far-future timestamps included) change nothing."""
    port = _free_port()
    rx = MavLink(f"udpin:127.0.0.1:{port}", source_system=1, source_component=191, signing=SigningConfig(KEY))
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
            base = _now_stamp()  # at least the receiver's own signing timestamp
            newest = base  # the receiver's timestamp: the newest it has seen or made
            last_good: dict[tuple[int, int], int] = {}
            clock = base
            for key_kind, (sysid, compid), jump in steps:
                clock += 100
                stamp = max(1, (last_good.get((sysid, compid), clock)) + jump)
                mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
                if key_kind != "unsigned":
                    mav.signing.secret_key = KEY if key_kind == "right" else bytes(32)
                    mav.signing.sign_outgoing = True
                    mav.signing.timestamp = stamp
                frame = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mav)
                got = _deliver(rx, tx, port, [frame])
                previous = last_good.get((sysid, compid))
                fresh_enough = stamp + 6_000_000 >= newest if previous is None else stamp > previous
                should_pass = key_kind == "right" and fresh_enough
                assert len(got) == int(should_pass), (key_kind, sysid, jump, stamp, previous)
                if should_pass:
                    last_good[(sysid, compid)] = stamp
                    newest = max(newest, stamp)
    finally:
        rx.close()
