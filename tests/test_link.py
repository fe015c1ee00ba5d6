"""Links: bad bytes, CRC, unknown ids and signing failures are counted and dropped; keys checked."""

from __future__ import annotations

import os
import socket
import time

import pytest

from panodock.dialect import mavlink
from panodock.link import LinkError, MavLink
from panodock.signing import KeyFileError, SigningConfig, load_key, write_new_key


def _poll_until(link, n, timeout=2.0):
    got, deadline = [], time.monotonic() + timeout
    while len(got) < n and time.monotonic() < deadline:
        got.extend(link.poll())
        time.sleep(0.002)
    return got


def _heartbeat_bytes(mav):
    return mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mav)


@pytest.fixture
def rx(udp_port):
    link = MavLink(f"udpin:127.0.0.1:{udp_port}", source_system=191, source_component=191)
    yield link
    link.close()


def _raw_sender():
    return socket.socket(socket.AF_INET, socket.SOCK_DGRAM)


def test_malformed_bad_crc_and_unknown_ids_are_counted_and_good_data_still_flows(rx, udp_port):
    encoder = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    good = bytearray(_heartbeat_bytes(encoder))
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0xFF
    unknown = bytearray(good)
    unknown[7:10] = (60000).to_bytes(3, "little")  # id nobody defines (CRC is then wrong too)
    with _raw_sender() as s:
        for payload in (b"\x00\x01garbage\x02", bytes(bad_crc), bytes(unknown), bytes(good)):
            s.sendto(payload, ("127.0.0.1", udp_port))
    got = _poll_until(rx, 1)
    assert [m.get_type() for m in got] == ["HEARTBEAT"]
    time.sleep(0.05)
    rx.poll()
    assert rx.stats.malformed >= 1
    assert rx.stats.bad_crc == 1
    assert rx.stats.unknown_id == 1
    assert rx.stats.received == 1


def test_unsigned_and_wrongly_keyed_frames_are_rejected_radio_status_accepted(udp_port, key_file):
    key = load_key(key_file)
    rx = MavLink(f"udpin:127.0.0.1:{udp_port}", source_system=191, source_component=191,
                 signing=SigningConfig(key))
    plain = MavLink(f"udpout:127.0.0.1:{udp_port}", source_system=2, source_component=1)
    wrong = MavLink(f"udpout:127.0.0.1:{udp_port}", source_system=3, source_component=1,
                    signing=SigningConfig(bytes(32)))
    good = MavLink(f"udpout:127.0.0.1:{udp_port}", source_system=4, source_component=1,
                   signing=SigningConfig(key))
    try:
        hb = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
        plain.send(hb)
        wrong.send(hb)
        plain.send(mavlink.MAVLink_radio_status_message(200, 180, 90, 10, 5, 0, 0))
        good.send(hb)
        got = _poll_until(rx, 2)
        assert sorted((m.get_type(), m.get_srcSystem()) for m in got) == [("HEARTBEAT", 4), ("RADIO_STATUS", 2)]
        assert rx.stats.unsigned_rejected == 1
        assert rx.stats.bad_signature == 1
    finally:
        for link in (rx, plain, wrong, good):
            link.close()


def test_replayed_signed_frame_is_rejected(udp_port, key_file):
    key = load_key(key_file)
    rx = MavLink(f"udpin:127.0.0.1:{udp_port}", source_system=191, source_component=191,
                 signing=SigningConfig(key))
    encoder = mavlink.MAVLink(None, srcSystem=9, srcComponent=1)
    encoder.signing.secret_key = key
    encoder.signing.sign_outgoing = True
    encoder.signing.timestamp = int((time.time() - 1420070400) * 100_000)
    frame = _heartbeat_bytes(encoder)
    try:
        with _raw_sender() as s:
            s.sendto(frame, ("127.0.0.1", udp_port))
            assert len(_poll_until(rx, 1)) == 1
            s.sendto(frame, ("127.0.0.1", udp_port))  # the same bytes again: old timestamp
        time.sleep(0.05)
        assert rx.poll() == []
        assert rx.stats.bad_signature == 1
    finally:
        rx.close()


def test_key_files(tmp_path):
    path = tmp_path / "k.key"
    key = write_new_key(path)
    assert load_key(path) == key and len(key) == 32
    assert os.stat(path).st_mode & 0o777 == 0o600
    with pytest.raises(KeyFileError, match="exists"):
        write_new_key(path)
    os.chmod(path, 0o644)
    with pytest.raises(KeyFileError, match="chmod 600"):
        load_key(path)
    short = tmp_path / "short.key"
    short.write_bytes(b"abc")
    os.chmod(short, 0o600)
    with pytest.raises(KeyFileError, match=str(short)):
        load_key(short)
    with pytest.raises(KeyFileError, match="cannot read"):
        load_key(tmp_path / "missing.key")


def test_bad_urls_are_refused_with_reason():
    with pytest.raises(LinkError, match="unsupported MAVLink URL"):
        MavLink("carrier-pigeon:1", source_system=1, source_component=1)
    with pytest.raises(LinkError, match="baud"):
        MavLink("/dev/ttyUSB9", source_system=1, source_component=1)
    with pytest.raises(LinkError, match="cannot open"):
        MavLink("/dev/does-not-exist:57600", source_system=1, source_component=1)
