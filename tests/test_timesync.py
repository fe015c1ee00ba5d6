"""The pad's clock over TIMESYNC: offset from the shortest round trip, a pad restart, stray answers,
and a frame that spent 0.8 s on the radio judged stale by the feed."""

from __future__ import annotations

import pytest

from air.pad_feed import PadFeed
from ground.broadcaster import PadBroadcaster, PadHealth
from panodock.dialect import mavlink
from panodock.persons_codec import PadPerson, PersonsFrame, encode_frame
from panodock.timesync import NS, PadClock, timesync_answer
from tests.fake_links import RecordingLink


def test_offset_comes_from_the_shortest_round_trip():
    clock = PadClock()
    for sent, pad_time, received in ((10.0, 3.10, 10.30), (11.0, 4.02, 11.04), (12.0, 5.15, 12.20)):
        ts1 = PadClock.request_ts1(sent)
        clock.sent(ts1)
        assert clock.answer(ts1, int(pad_time * NS), received)
    best = clock.best
    assert best.rtt_s == pytest.approx(0.04) and clock.offset_s == pytest.approx(4.02 - 11.02)
    assert clock.transit_s(6.0, 13.5) == pytest.approx(13.5 - (6.0 + 7.0))
    assert clock.transit_s(6.0, 12.9) == 0.0  # clock error never makes a frame younger than sent


def test_a_restarted_pad_starts_the_estimate_over_and_stray_answers_are_ignored():
    clock = PadClock()
    ts1 = PadClock.request_ts1(10.0)
    clock.sent(ts1)
    clock.answer(ts1, int(500.0 * NS), 10.02)
    assert not clock.answer(ts1, int(500.0 * NS), 10.03)  # a duplicate
    assert not clock.answer(PadClock.request_ts1(9.0), int(1.0 * NS), 10.04)  # never asked
    assert clock.ignored == 2
    ts1 = PadClock.request_ts1(11.0)
    clock.sent(ts1)
    clock.answer(ts1, int(0.5 * NS), 11.3)  # the pad's clock began again at zero
    assert clock.restarts == 1 and clock.offset_s == pytest.approx(0.5 - 11.15)


def test_the_pad_answers_requests_only():
    assert timesync_answer(0, 123, 2.5) == (2_500_000_000, 123)
    assert timesync_answer(7, 123, 2.5) is None and timesync_answer(0, 0, 2.5) is None
    link = RecordingLink()
    pad = PadBroadcaster(link, pad_id=1, budget_bytes_per_s=1e5)
    assert pad.answer_timesync(mavlink.MAVLink_timesync_message(0, 99), pad_time_s=1.25)
    assert not pad.answer_timesync(mavlink.MAVLink_timesync_message(5, 99), pad_time_s=1.25)
    assert [(m.tc1, m.ts1) for m in link.sent] == [(1_250_000_000, 99)]


def _from_pad(msg):
    mav = mavlink.MAVLink(None, srcSystem=200, srcComponent=100)
    return mavlink.MAVLink(None).decode(bytearray(msg.pack(mav)))


def test_a_frame_held_on_the_radio_is_stale_once_the_pad_clock_is_known():
    radio = RecordingLink()  # the air unit's pad link
    feed = PadFeed(radio, feed_timeout_s=0.5, pad_id=1, pad_sysid=200)
    feed.pad_position = (0.0, 0.0, 0.0)
    pad = PadBroadcaster(radio, pad_id=1, budget_bytes_per_s=1e5)
    pad.send_status(PadHealth(), now=3.5, time_boot_ms=3500)
    feed.handle(_from_pad(radio.sent.pop()), 11.3)
    frame = PersonsFrame(1, 5, 3500, 40, (PadPerson(2.0, 0.0, 0.9, 1),))  # sent at pad time 3.5 s
    for msg in encode_frame(frame):
        feed.handle(_from_pad(msg), 11.3)  # arrives 0.8 s after it was sent
    assert feed.snapshot(11.3).known  # without the pad's clock: 40 ms old, fresh
    feed.ask_pad_time(10.0)
    request = radio.sent[-1]
    assert request.get_type() == "TIMESYNC" and request.tc1 == 0
    feed.handle(_from_pad(mavlink.MAVLink_timesync_message(int(3.02 * NS), request.ts1)), 10.04)
    for msg in encode_frame(PersonsFrame(1, 6, 3500, 40, frame.persons)):
        feed.handle(_from_pad(msg), 11.3)
    snap = feed.snapshot(11.3)
    assert not snap.known and snap.age_s == pytest.approx(0.8 + 0.04)
    assert snap.reason == "stale (0.84 s old, 0.80 s of it on the radio)"
