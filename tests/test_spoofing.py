"""Spoofing and replay on the pad link (and the FCU link): each attack is rejected and counted,
and the feed it aims at stays unknown; the signing key file must be private.

Frames go over real UDP into the air unit's signed ``MavLink`` and its ``PadFeed``.
"""

from __future__ import annotations

import os
import socket
import time
from pathlib import Path

import pytest

from air.pad_feed import PadFeed
from air.vehicle import Px4Vehicle
from panodock.dialect import mavlink
from panodock.link import MavLink
from panodock.persons_codec import PadPerson, PersonsFrame, encode_frame
from panodock.signing import KeyFileError, SigningConfig, load_key, write_new_key

KEY = bytes(range(32))
EPOCH_2015 = 1420070400.0
HEALTHY = mavlink.PANODOCK_PAD_HEALTH_HEALTHY


def _stamp(offset_s: float = 0.0) -> int:
    return int((time.time() + offset_s - EPOCH_2015) * 100_000)


def _encoder(key: bytes | None, *, sysid: int = 200, stamp: int | None = None) -> mavlink.MAVLink:
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=100)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.timestamp = _stamp() if stamp is None else stamp
    return mav


def _status(pad_id: int = 1):
    return mavlink.MAVLink_panodock_pad_status_message(1000, 0, 2**31 - 1, 2**31 - 1, 0, 3000, 10, 320, 320, 320,
                                                       0, 60, pad_id, HEALTHY, 30)


def _frame_bytes(mav: mavlink.MAVLink, seq: int, persons=(), pad_id: int = 1) -> bytes:
    return b"".join(m.pack(mav) for m in encode_frame(PersonsFrame(pad_id, seq, 1000 + seq, 40, tuple(persons))))


class _PadLink:
    """The air unit's side of the pad link: a signed MavLink, its PadFeed, and a raw sender."""

    def __init__(self, udp_port: int) -> None:
        self.port = udp_port
        self.rx = MavLink(f"udpin:127.0.0.1:{udp_port}", source_system=1, source_component=191,
                          signing=SigningConfig(KEY))
        self.feed = PadFeed(self.rx, feed_timeout_s=0.5, pad_id=1)
        self.feed.pad_position = (0.0, 0.0, 0.0)
        self.tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def send(self, *datagrams: bytes) -> list:
        got = []
        for data in datagrams:
            self.tx.sendto(data, ("127.0.0.1", self.port))
        deadline = time.monotonic() + 0.2
        while time.monotonic() < deadline:
            msgs = self.rx.poll()
            got.extend(msgs)
            for msg in msgs:
                self.feed.handle(msg, time.monotonic())
            if not msgs and got:
                break
            time.sleep(0.002)
        return got

    def close(self) -> None:
        self.tx.close()
        self.rx.close()


@pytest.fixture
def pad(udp_port):
    link = _PadLink(udp_port)
    yield link
    link.close()


def _nobody_claim(mav: mavlink.MAVLink, seq: int = 500) -> tuple[bytes, bytes]:
    return _frame_bytes(mav, seq), _status().pack(mav)


def test_unsigned_frames_are_rejected_counted_and_the_feed_stays_unknown(pad):
    got = pad.send(*_nobody_claim(_encoder(None)))
    assert got == []
    assert pad.rx.stats.unsigned_rejected == 2 and pad.rx.stats.received == 0
    assert pad.feed.frames_received == 0 and not pad.feed.snapshot().known


def test_frames_signed_with_another_key_are_rejected_and_counted(pad):
    got = pad.send(*_nobody_claim(_encoder(bytes(32))))
    assert got == []
    assert pad.rx.stats.bad_signature == 2 and pad.rx.stats.unsigned_rejected == 0
    assert not pad.feed.snapshot().known


def test_a_replayed_frame_is_rejected_and_counted(pad):
    mav = _encoder(KEY)
    person = (PadPerson(1.0, 0.5, 0.9, 1),)
    frame, status = _frame_bytes(mav, 1, person), _status().pack(mav)
    assert len(pad.send(frame, status)) == 2 and pad.feed.snapshot().known
    later_empty = _frame_bytes(mav, 2)
    assert len(pad.send(later_empty)) == 1  # the pad sees nobody now
    assert pad.send(frame) == []  # an attacker replays the old frame with the person in it ...
    assert pad.rx.stats.bad_signature == 1
    assert pad.feed.snapshot().persons == ()  # ... and the newest (empty) frame stands


def test_an_old_timestamp_is_rejected_on_a_new_stream_and_behind_the_stream(pad):
    recorded = _encoder(KEY, stamp=_stamp(-120.0))  # recorded two minutes ago
    assert pad.send(*_nobody_claim(recorded)) == []
    assert pad.rx.stats.bad_signature == 2
    current = _encoder(KEY)
    assert len(pad.send(_frame_bytes(current, 10))) == 1
    behind = _encoder(KEY, stamp=current.signing.timestamp - 50)  # older than what the stream sent
    assert pad.send(_frame_bytes(behind, 11)) == []
    assert pad.rx.stats.bad_signature == 3


def test_a_forged_far_future_timestamp_does_not_lock_out_the_genuine_pad(pad):
    """pymavlink kept the timestamp of a frame whose signature failed: one forged frame with a
    far-future timestamp made every genuine frame after it 'old' (no key needed)."""
    forged = _encoder(bytes(32), stamp=_stamp(86400.0 * 365))
    assert pad.send(_frame_bytes(forged, 1)) == []
    genuine = _encoder(KEY)
    got = pad.send(_frame_bytes(genuine, 2), _status().pack(genuine))
    assert [m.get_type() for m in got] == ["PANODOCK_PERSONS", "PANODOCK_PAD_STATUS"]
    assert pad.feed.snapshot().known and pad.rx.stats.bad_signature == 1


def test_a_corrupted_timestamp_does_not_lock_out_the_genuine_pad(pad):
    genuine = _encoder(KEY)
    frame = bytearray(_frame_bytes(genuine, 1))
    frame[-7] ^= 0x80  # the top byte of the 48-bit timestamp (not covered by the CRC)
    assert pad.send(bytes(frame)) == []
    assert len(pad.send(_frame_bytes(genuine, 2))) == 1


def test_a_foreign_pad_id_is_rejected_and_counted(pad):
    mav = _encoder(KEY, sysid=201)
    got = pad.send(_frame_bytes(mav, 1, pad_id=2), _status(pad_id=2).pack(mav))
    assert len(got) == 2  # the signature is fine (a pad of the same site) ...
    assert pad.feed.foreign_pad == 2 and pad.feed.frames_received == 0  # ... but not our pad
    assert not pad.feed.snapshot().known


def test_a_foreign_system_id_with_our_pad_id_is_rejected(pad):
    mav = _encoder(KEY, sysid=77)
    pad.send(_frame_bytes(mav, 1), _status().pack(mav))
    assert pad.feed.frames_received == 0 and pad.feed.foreign_system == 2


def test_a_truncated_datagram_does_not_swallow_the_genuine_frames_after_it(pad):
    genuine = _encoder(KEY)
    pad.send(b"\xfd\xff")
    got = pad.send(*[_frame_bytes(genuine, seq) for seq in range(3)])
    assert len(got) == 3 and pad.rx.stats.malformed == 1  # the stub is counted, nothing else lost


def test_the_fcu_link_ignores_telemetry_from_a_foreign_system_id(udp_port):
    link = MavLink(f"udpin:127.0.0.1:{udp_port}", source_system=1, source_component=191)
    vehicle = Px4Vehicle(link, target_system=1)
    other = mavlink.MAVLink(None, srcSystem=2, srcComponent=1)
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
            for msg in (mavlink.MAVLink_heartbeat_message(2, mavlink.MAV_AUTOPILOT_PX4, 0x81, 6 << 16, 4, 3),
                        mavlink.MAVLink_local_position_ned_message(0, 1.0, 2.0, -3.0, 0, 0, 0)):
                tx.sendto(msg.pack(other), ("127.0.0.1", udp_port))
            time.sleep(0.02)
            msgs = link.poll()
        assert [m.get_srcSystem() for m in msgs] == [2, 2]
        for msg in msgs:
            vehicle._handle(msg, 1.0)
        snap = vehicle.snapshot(1.0)
        assert not snap.connected and snap.position is None and not snap.armed
    finally:
        link.close()


# ---------------------------------------------------------------------------------- key files
@pytest.mark.parametrize("mode", [0o644, 0o640, 0o604, 0o660, 0o610])
def test_a_key_file_others_can_read_or_use_is_refused(tmp_path, mode):
    path = tmp_path / "pad.key"
    path.write_text(KEY.hex() + "\n")
    os.chmod(path, mode)
    with pytest.raises(KeyFileError, match=f"mode {mode:04o}.*chmod 600"):
        load_key(path)


@pytest.mark.parametrize("mode", [0o600, 0o400])
def test_a_private_key_file_is_accepted(tmp_path, mode):
    path = tmp_path / "pad.key"
    path.write_bytes(KEY)
    os.chmod(path, mode)
    assert load_key(path) == KEY


def test_a_new_key_is_private_whatever_the_umask(tmp_path):
    old = os.umask(0)
    try:
        write_new_key(tmp_path / "new.key")
    finally:
        os.umask(old)
    assert os.stat(tmp_path / "new.key").st_mode & 0o777 == 0o600


def test_the_air_unit_refuses_to_start_with_an_open_key_file(tmp_path, capsys, udp_port):
    from air.cli import main

    key = tmp_path / "pad.key"
    key.write_text(KEY.hex())
    os.chmod(key, 0o644)
    code = main(["--key", str(key), "--params", str(tmp_path / "params.json"), "--log", str(tmp_path / "ev.jsonl"),
                 "--fcu", f"udpin:127.0.0.1:{udp_port}", "--pad", f"udpin:127.0.0.1:{udp_port}"])
    assert code == 2
    assert "chmod 600" in capsys.readouterr().err
    assert not Path(tmp_path / "ev.jsonl").exists()
