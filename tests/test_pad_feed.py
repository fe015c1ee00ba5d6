"""The air unit's pad feed: fresh, complete, healthy and signed, or unknown (never 'clear')."""

from __future__ import annotations

import time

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
