"""The dialect: generated bindings match the XML, sizes, and round trips over real UDP sockets."""

from __future__ import annotations

import importlib.util
import math
import re
import time

import pytest

from mavlink_dialect import XML_PATH
from mavlink_dialect.generate import BINDINGS_PATH, MAX_PAYLOAD, generate, payload_sizes
from panodock.dialect import mavlink
from panodock.drone_fix_codec import FLAG_RANGE_FROM_HEIGHT, DroneFix, encode_fix
from panodock.link import MavLink
from panodock.persons_codec import (FrameAssembler, PadPerson, PersonsFrame, decode_part, encode_frame,
                                    quantize_position)
from panodock.signing import SigningConfig, load_key


def test_checked_in_bindings_match_the_xml(tmp_path):
    fresh = tmp_path / "panodock.py"
    generate(fresh)
    assert fresh.read_bytes() == BINDINGS_PATH.read_bytes()


def test_payloads_fit_mavlink_limit_and_the_radio_budget():
    sizes = payload_sizes()
    assert set(sizes) == {"PANODOCK_PERSONS", "PANODOCK_PAD_STATUS", "PANODOCK_LANDING_STATE",
                          "PANODOCK_DRONE_FIX"}
    assert all(size <= MAX_PAYLOAD for size in sizes.values())
    assert sizes["PANODOCK_PERSONS"] == 51
    assert sizes["PANODOCK_LANDING_STATE"] == 29  # 28 before the cause extension
    assert sizes["PANODOCK_DRONE_FIX"] == 33  # 58 bytes signed on the wire: 1,740 B/s at 30 Hz


def _pair(port, key=None, sign_rx=True):
    rx_sign = SigningConfig(key) if (key and sign_rx) else None
    rx = MavLink(f"udpin:127.0.0.1:{port}", source_system=191, source_component=191, signing=rx_sign)
    tx = MavLink(f"udpout:127.0.0.1:{port}", source_system=200, source_component=100,
                 signing=SigningConfig(key) if key else None)
    return rx, tx


def _receive(link, n, timeout=2.0):
    got, deadline = [], time.monotonic() + timeout
    while len(got) < n and time.monotonic() < deadline:
        got.extend(link.poll())
        time.sleep(0.002)
    return got


def _all_messages():
    frame = PersonsFrame(pad_id=3, frame_seq=65535, time_boot_ms=4_000_000_000, latency_ms=42,
                         persons=(PadPerson(-1.2, 2.5, 0.91, 7), PadPerson(12.7, -12.7, 0.4, 255)))
    status = mavlink.MAVLink_panodock_pad_status_message(
        time_boot_ms=123, calibration_crc=0xDEADBEEF, lat=601234567, lon=-221234567,
        faults=mavlink.PANODOCK_PAD_FAULT_DETECTOR_SLOW, detector_rate_chz=2950, latency_ms=38,
        fisheye_cx=320, fisheye_cy=321, fisheye_radius=300, yaw_offset_cdeg=-9000, range_dm=60,
        pad_id=3, health=mavlink.PANODOCK_PAD_HEALTH_DEGRADED, persons_rate_hz=30)
    landing = mavlink.MAVLink_panodock_landing_state_message(
        time_boot_ms=99, spot_north=0.5, spot_east=-0.75, vehicle_north=1.0, vehicle_east=2.0,
        vehicle_down=-2.5, nearest_person_dm=12, pad_id=3, state=mavlink.PANODOCK_MISSION_STATE_HOVER,
        cause=mavlink.PANODOCK_LANDING_CAUSE_RETREAT_REACHED)
    fix = encode_fix(DroneFix(
        time_boot_ms=4_000_000_001, frame_seq=65535, latency_ms=41, pad_id=3, position=(0.42, -0.31, -2.5),
        covariance=((0.0004, 0.0001, 0.0), (0.0001, 0.0009, 0.0), (0.0, 0.0, 0.0225)),
        direction=(0.16, -0.12, -0.9798), quality=0.87, flags=FLAG_RANGE_FROM_HEIGHT, size_ratio=1.2))
    return encode_frame(frame) + [status, landing, fix]


@pytest.mark.parametrize("signed", [False, True])
def test_every_custom_message_round_trips_over_udp(udp_port, key_file, signed):
    key = load_key(key_file) if signed else None
    rx, tx = _pair(udp_port, key)
    try:
        sent = _all_messages()
        for msg in sent:
            tx.send(msg)
        got = _receive(rx, len(sent))
        assert [m.get_type() for m in got] == [m.get_type() for m in sent]
        for a, b in zip(sent, got):
            for name in a.get_fieldnames():
                assert getattr(b, name) == getattr(a, name), name
            assert (b.get_signed() if hasattr(b, "get_signed") else b._signed) == signed
        assert rx.stats.dropped == 0
    finally:
        rx.close()
        tx.close()


def test_multi_part_and_empty_frames_reassemble_over_udp(udp_port, key_file):
    key = load_key(key_file)
    rx, tx = _pair(udp_port, key)
    persons = tuple(PadPerson(north=0.1 * k - 1.0, east=1.0 - 0.2 * k, confidence=0.5, track_id=k + 1)
                    for k in range(23))
    frames = [PersonsFrame(1, 10, 1000, 20, persons), PersonsFrame(1, 11, 1033, 20, ())]
    try:
        messages = [m for f in frames for m in encode_frame(f)]
        assert len(messages) == 4  # 3 parts + 1 empty
        for m in messages:
            tx.send(m)
        assembler = FrameAssembler()
        out = [f for m in _receive(rx, 4) if (f := assembler.add(m, 0.0)) is not None]
        assert [f.frame_seq for f in out] == [10, 11]
        assert [(p.north, p.east, p.track_id) for p in out[0].persons] == \
            [(round(p.north, 1), round(p.east, 1), p.track_id) for p in persons]
        assert out[1].persons == ()
    finally:
        rx.close()
        tx.close()


def test_incomplete_frame_is_dropped_never_half_emitted():
    persons = tuple(PadPerson(1.0, 1.0, 1.0, k + 1) for k in range(15))
    first, second = encode_frame(PersonsFrame(1, 5, 100, 0, persons))
    assembler = FrameAssembler(timeout_s=0.5)
    assert assembler.add(first, 0.0) is None
    later = encode_frame(PersonsFrame(1, 6, 133, 0, ()))[0]
    assert assembler.add(later, 1.0).frame_seq == 6
    assert assembler.stats.incomplete_dropped == 1
    assert assembler.add(second, 1.1) is None  # its first part is gone: still not emitted


def test_quantization_saturates_keeping_bearing():
    assert quantize_position(1.23, -4.56) == (12, -46)
    n, e = quantize_position(30.0, 15.0)
    assert (n, e) == (127, 64)
    assert math.isclose(math.atan2(e, n), math.atan2(15.0, 30.0), abs_tol=0.01)
    with pytest.raises(ValueError, match="finite"):
        quantize_position(float("nan"), 0.0)


def test_bad_parts_field_is_refused():
    msg = encode_frame(PersonsFrame(1, 1, 1, 0, ()))[0]
    msg.parts = 0x10  # index 1 of 0 parts
    with pytest.raises(ValueError, match="bad parts"):
        decode_part(msg)
    assembler = FrameAssembler()
    assert assembler.add(msg, 0.0) is None and assembler.stats.malformed == 1


# -- PANODOCK_LANDING_STATE.cause: a MAVLink 2 extension, so decoders from before it still work ----

@pytest.fixture(scope="module")
def before_cause(tmp_path_factory):
    """The bindings of the dialect as it was before the cause extension (generated from the XML without it)."""
    folder = tmp_path_factory.mktemp("before_cause")
    xml = XML_PATH.read_text(encoding="utf-8")
    old_xml = re.sub(r"\s*<extensions/>\s*<field [^>]*name=\"cause\".*?</field>", "", xml, flags=re.S)
    assert "<extensions/>" not in old_xml and 'name="cause"' not in old_xml
    (folder / "panodock.xml").write_text(old_xml, encoding="utf-8")
    generate(folder / "bindings.py", folder / "panodock.xml")
    spec = importlib.util.spec_from_file_location("panodock_before_cause", folder / "bindings.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_LANDING = dict(time_boot_ms=7, spot_north=1.5, spot_east=-2.0, vehicle_north=0.25, vehicle_east=0.5,
                vehicle_down=-3.0, nearest_person_dm=14, pad_id=2,
                state=mavlink.PANODOCK_MISSION_STATE_EMERGENCY_LANDING)


def _packed(bindings, **fields) -> bytes:
    return bindings.MAVLink_panodock_landing_state_message(**fields).pack(bindings.MAVLink(None, 1, 191))


def test_landing_cause_rides_after_the_old_payload_and_round_trips():
    wire = _packed(mavlink, **_LANDING, cause=mavlink.PANODOCK_LANDING_CAUSE_HOVER_TIMEOUT)
    assert mavlink.PANODOCK_LANDING_CAUSE_HOVER_TIMEOUT == 3
    assert wire[1] == 29 and wire[10 + 28] == 3  # payload length; the cause is its last byte
    got = mavlink.MAVLink(None).decode(bytearray(wire))
    assert got.cause == 3 and got.state == mavlink.PANODOCK_MISSION_STATE_EMERGENCY_LANDING
    assert (got.time_boot_ms, got.spot_east, got.nearest_person_dm, got.pad_id) == (7, -2.0, 14, 2)


def test_an_old_format_landing_state_decodes_with_cause_unknown(before_cause):
    assert "cause" not in before_cause.MAVLink_panodock_landing_state_message.fieldnames
    assert before_cause.MAVLink_panodock_landing_state_message.crc_extra == \
        mavlink.MAVLink_panodock_landing_state_message.crc_extra == 135  # extensions are outside CRC_EXTRA
    old_wire = _packed(before_cause, **_LANDING)
    assert old_wire[1] == 28
    got = mavlink.MAVLink(None).decode(bytearray(old_wire))
    assert got.cause == mavlink.PANODOCK_LANDING_CAUSE_UNKNOWN == 0
    assert [getattr(got, k) for k in _LANDING] == list(_LANDING.values())
    assert _packed(mavlink, **_LANDING, cause=0) == old_wire  # MAVLink 2 drops the trailing zero


def test_a_decoder_from_before_the_cause_reads_a_new_landing_state(before_cause):
    wire = _packed(mavlink, **_LANDING, cause=mavlink.PANODOCK_LANDING_CAUSE_SPOT_UNSAFE)
    got = before_cause.MAVLink(None).decode(bytearray(wire))
    assert got.get_type() == "PANODOCK_LANDING_STATE" and not hasattr(got, "cause")
    assert [getattr(got, k) for k in _LANDING] == list(_LANDING.values())
