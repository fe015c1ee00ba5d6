"""The air unit's pad feed: fresh, complete, healthy and signed, or unknown (never 'clear')."""

from __future__ import annotations

import time

import pytest

from air.pad_feed import PadFeed, PadStatus, judge_feed
from ground.broadcaster import PadBroadcaster, PadHealth
from panodock.dialect import mavlink
from panodock.link import MavLink
from panodock.persons_codec import PadPerson, PersonsFrame
from panodock.signing import SigningConfig, load_key
from tests.fake_links import RecordingLink

HEALTHY = PadStatus(0.0, mavlink.PANODOCK_PAD_HEALTH_HEALTHY, 0, 30.0, 40)
PAD = (10.0, -2.0, 0.0)


def _frame(*persons):
    return PersonsFrame(1, 7, 1000, 50, tuple(persons))


def test_fresh_frame_gives_persons_in_local_ned():
    snap = judge_feed(1.0, _frame(PadPerson(1.0, 2.0, 0.9, 3)), 0.9, HEALTHY, feed_timeout_s=0.5, pad_position=PAD)
    assert snap.known and snap.reason == "fresh"
    assert [(p.north, p.east, p.track_id) for p in snap.persons] == [(11.0, 0.0, 3)]
    assert abs(snap.age_s - 0.15) < 1e-9  # receive age 0.1 s + pad latency 50 ms


def test_every_kind_of_unknown():
    assert judge_feed(1.0, None, None, HEALTHY, feed_timeout_s=0.5, pad_position=PAD).reason == "no pad data yet"
    stale = judge_feed(2.0, _frame(), 1.0, HEALTHY, feed_timeout_s=0.5, pad_position=PAD)
    assert not stale.known and stale.reason == "stale (1.05 s old)"
    old_status = judge_feed(4.0, _frame(), 3.9, HEALTHY, feed_timeout_s=0.5, pad_position=PAD)
    assert old_status.reason == "no pad status"
    sick = PadStatus(0.0, mavlink.PANODOCK_PAD_HEALTH_UNHEALTHY, mavlink.PANODOCK_PAD_FAULT_CAMERA_STALLED, 0, 0)
    assert judge_feed(0.1, _frame(), 0.05, sick, feed_timeout_s=0.5, pad_position=PAD).reason == \
        "pad unhealthy: camera stalled"
    assert judge_feed(0.1, _frame(), 0.05, HEALTHY, feed_timeout_s=0.5, pad_position=None).reason == \
        "pad position not known yet"


def test_feed_over_udp_drops_unsigned_spoof_and_foreign_pad(udp_port, key_file):
    key = load_key(key_file)
    rx = MavLink(f"udpin:127.0.0.1:{udp_port}", source_system=1, source_component=191, signing=SigningConfig(key))
    pad_link = MavLink(f"udpout:127.0.0.1:{udp_port}", source_system=200, source_component=100,
                       signing=SigningConfig(key))
    spoof_link = MavLink(f"udpout:127.0.0.1:{udp_port}", source_system=200, source_component=100)
    feed = PadFeed(rx, feed_timeout_s=0.5, pad_id=1)
    feed.pad_position = (0.0, 0.0, 0.0)
    pad = PadBroadcaster(pad_link, pad_id=1, budget_bytes_per_s=5000)
    spoof = PadBroadcaster(spoof_link, pad_id=1, budget_bytes_per_s=5000)
    other = PadBroadcaster(MavLink(f"udpout:127.0.0.1:{udp_port}", source_system=201, source_component=100,
                                   signing=SigningConfig(key)), pad_id=2, budget_bytes_per_s=5000)
    try:
        now = time.monotonic()
        pad.send_status(PadHealth(), now=now, time_boot_ms=1)
        pad.publish((PadPerson(1.5, 0.0, 0.9, 1),), now=now, capture_time=now, time_boot_ms=1)
        spoof.publish((), now=now + 0.05, capture_time=now, time_boot_ms=2)
        other.publish((), now=now + 0.05, capture_time=now, time_boot_ms=2)
        deadline = time.monotonic() + 2
        while time.monotonic() < deadline and (feed.frames_received < 1 or feed.foreign_pad < 1
                                               or rx.stats.unsigned_rejected < 1):
            for msg in rx.poll():
                feed.handle(msg, time.monotonic())
            time.sleep(0.005)
        snap = feed.snapshot()
        assert snap.known and [(p.north, p.east) for p in snap.persons] == [(1.5, 0.0)]
        assert rx.stats.unsigned_rejected == 1 and feed.foreign_pad == 1
    finally:
        for link in (rx, pad_link, spoof_link, other.link):
            link.close()


def test_broadcaster_keeps_within_its_byte_budget():
    class CountingLink:
        signing = SigningConfig(bytes(32))
        mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)

        def __init__(self):
            self.sent = []

        def send(self, msg):
            self.sent.append(msg)

    link = CountingLink()
    ten = tuple(PadPerson(1.0 + 0.1 * k, -1.0, 0.9, k + 1) for k in range(10))
    pad = PadBroadcaster(link, pad_id=1, budget_bytes_per_s=1140.0, max_rate_hz=30.0)  # 15 frames/s of 76 B
    sent = sum(pad.publish(ten, now=k / 30.0, capture_time=k / 30.0, time_boot_ms=k) for k in range(300))
    assert 140 <= sent <= 155 + 4  # ~15 Hz over 10 s, plus the initial bucket
    assert pad.frames_skipped == 300 - sent
    pad.send_status(PadHealth(), now=10.0, time_boot_ms=10_000)
    assert link.sent[-1].faults & mavlink.PANODOCK_PAD_FAULT_LINK_SATURATED


def _publish_at(pad, times):
    return [pad.publish((), now=t, capture_time=t, time_boot_ms=int(t * 1000)) for t in times]


def test_rate_cap_lets_jitter_and_a_backlog_through_but_halves_a_doubled_rate():
    pad = PadBroadcaster(RecordingLink(), pad_id=1, budget_bytes_per_s=1e6, max_rate_hz=30.0)
    jittered = [k / 30.0 + (0.012 if k % 2 else -0.012) for k in range(1, 61)]
    assert all(_publish_at(pad, jittered))  # ±12 ms around 30 Hz: nothing skipped
    backlog = [3.0] * 5  # a stalled sender releasing the hand-off (4) plus the frame in hand at once
    assert all(_publish_at(pad, backlog))
    pad = PadBroadcaster(RecordingLink(), pad_id=1, budget_bytes_per_s=1e6, max_rate_hz=30.0)
    doubled = [k / 60.0 for k in range(1, 601)]  # 10 s at 60 Hz
    sent = sum(_publish_at(pad, doubled))
    assert sent == 300 + 7  # 30 Hz on average plus the initial burst of 0.25 s (7.5 frames)
    assert pad.sent_rate_hz(10.0) == 30.0


def _drone_fix(time_boot_ms: int = 1000):
    from panodock.drone_fix_codec import FLAG_RANGE_FROM_HEIGHT, DroneFix

    return DroneFix(time_boot_ms, 5, 30, 1, (0.2, -0.1, -2.0),
                    ((0.0004, 0.0, 0.0), (0.0, 0.0004, 0.0), (0.0, 0.0, 0.01)),
                    (0.0995037, -0.0497519, -0.9938079), 0.9, FLAG_RANGE_FROM_HEIGHT, 1.1)


def test_drone_fixes_over_udp_signed_pass_unsigned_and_foreign_system_are_dropped_and_counted(udp_port, key_file):
    key = load_key(key_file)
    rx = MavLink(f"udpin:127.0.0.1:{udp_port}", source_system=1, source_component=191, signing=SigningConfig(key))
    pad = PadBroadcaster(MavLink(f"udpout:127.0.0.1:{udp_port}", source_system=200, source_component=100,
                                 signing=SigningConfig(key)), pad_id=1, budget_bytes_per_s=5000)
    unsigned = PadBroadcaster(MavLink(f"udpout:127.0.0.1:{udp_port}", source_system=200, source_component=100),
                              pad_id=1, budget_bytes_per_s=5000)
    foreign = PadBroadcaster(MavLink(f"udpout:127.0.0.1:{udp_port}", source_system=201, source_component=100,
                                     signing=SigningConfig(key)), pad_id=1, budget_bytes_per_s=5000)
    feed = PadFeed(rx, feed_timeout_s=0.5, pad_id=1, pad_sysid=200)
    try:
        now = time.monotonic()
        assert pad.publish_fix(_drone_fix(), now=now, capture_time=now - 0.03)
        assert unsigned.publish_fix(_drone_fix(), now=now, capture_time=now)
        assert foreign.publish_fix(_drone_fix(), now=now, capture_time=now)
        deadline = time.monotonic() + 2
        while time.monotonic() < deadline and (feed.fixes_received < 1 or feed.fixes_foreign < 1
                                               or rx.stats.unsigned_rejected < 1):
            for msg in rx.poll():
                feed.handle(msg, time.monotonic())
            time.sleep(0.005)
        assert (feed.fixes_received, feed.fixes_foreign, feed.foreign_system, rx.stats.unsigned_rejected) == (1, 1, 1, 1)
        fixes = feed.take_drone_fixes()
        assert len(fixes) == 1 and feed.take_drone_fixes() == []
        got = fixes[0]
        assert got.fix.position == (0.2, -0.1, -2.0) and got.fix.latency_ms == 30
        assert got.capture_at is None  # no TIMESYNC answer yet: arrival less the pad's latency
        assert got.capture_time() == pytest.approx(got.received_at - 0.03)
    finally:
        for link in (rx, pad.link, unsigned.link, foreign.link):
            link.close()


def test_drone_fix_capture_time_is_mapped_through_timesync_and_malformed_fixes_are_counted():
    from panodock.drone_fix_codec import encode_fix

    feed = PadFeed(RecordingLink(), feed_timeout_s=0.5, pad_id=1, pad_sysid=0)
    feed.ask_pad_time(100.0)  # the pad's clock is 60 s behind ours; answered at once
    ts1 = feed.link.sent[-1].ts1
    feed.handle(mavlink.MAVLink_timesync_message(int(40.0 * 1e9), ts1), 100.0)
    msg = encode_fix(_drone_fix(time_boot_ms=39_900))
    feed.handle(msg, 100.05)
    (got,) = feed.take_drone_fixes()
    assert got.capture_at == pytest.approx(99.9)
    bad = encode_fix(_drone_fix())
    bad.dir_north = bad.dir_east = bad.dir_down = 0
    feed.handle(bad, 100.1)
    assert feed.fixes_malformed == 1 and feed.take_drone_fixes() == []


def test_drone_fixes_yield_to_the_persons_within_the_byte_budget_and_keep_their_rate():
    link = RecordingLink()
    pad = PadBroadcaster(link, pad_id=1, budget_bytes_per_s=1e6, max_rate_hz=30.0)
    pad.fix_rate_hz = 10.0
    sent = sum(pad.publish_fix(_drone_fix(), now=k / 30.0, capture_time=k / 30.0) for k in range(1, 301))
    assert sent == 100  # 10 Hz over 10 s
    tight = PadBroadcaster(RecordingLink(), pad_id=1, budget_bytes_per_s=500.0, max_rate_hz=30.0)  # 125 B bucket
    ten = tuple(PadPerson(1.0, -1.0, 0.9, k + 1) for k in range(10))
    assert tight.publish(ten, now=0.0, capture_time=0.0, time_boot_ms=0)  # 63 B: 62 B left
    assert not tight.publish_fix(_drone_fix(), now=0.0, capture_time=0.0)  # 45 B would leave 17 < 63
    assert tight.fixes_skipped == 1
    assert tight.publish_fix(_drone_fix(), now=0.5, capture_time=0.5)  # refilled: 125 - 45 >= 63
