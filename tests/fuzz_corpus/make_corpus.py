"""Writes the fuzzing seed corpus (run from the repository root: ``python tests/fuzz_corpus/make_corpus.py``).

Seeds are small valid (and a few deliberately broken) inputs of every parser the fuzz tests reach:
pad-link frames, parameter messages and files, scenario, waypoint, dataset and event-log files.
Signed frames use the test key ``bytes(range(32))`` and a fixed timestamp; the tests re-sign them
with fresh timestamps where the signing check should pass.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from panodock.dialect import mavlink
from panodock.persons_codec import PadPerson, PersonsFrame, encode_frame

HERE = Path(__file__).resolve().parent
KEY = bytes(range(32))
TIMESTAMP = 29_000_000_000_000  # 10 us units since 2015 (mid 2024)


def _encoder(sysid: int, compid: int, key: bytes | None) -> mavlink.MAVLink:
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.timestamp = TIMESTAMP
    return mav


def _persons(n: int) -> tuple[PadPerson, ...]:
    return tuple(PadPerson(north=3.0 * math.cos(k), east=3.0 * math.sin(k) + 0.1 * k, confidence=0.5 + k / 400,
                           track_id=k + 1) for k in range(n))


def pad_link_seeds() -> dict[str, bytes]:
    pad, wrong, plain = _encoder(200, 100, KEY), _encoder(200, 100, bytes(32)), _encoder(200, 100, None)
    seeds: dict[str, bytes] = {}
    for n in (0, 1, 10, 11, 150):
        parts = encode_frame(PersonsFrame(1, 7 + n, 123_456, 40, _persons(n)))
        for index, msg in enumerate(parts[:3] + parts[-1:] if len(parts) > 4 else parts):
            seeds[f"persons_{n}_part{index}"] = msg.pack(pad)
    status = mavlink.MAVLink_panodock_pad_status_message(1000, 0, 2**31 - 1, 2**31 - 1, 0, 3000, 10, 320, 320, 320,
                                                         0, 60, 1, mavlink.PANODOCK_PAD_HEALTH_HEALTHY, 30)
    seeds["pad_status"] = status.pack(pad)
    seeds["landing_state"] = mavlink.MAVLink_panodock_landing_state_message(
        5000, 0.5, -0.5, 1.0, 1.0, -2.0, 0xFFFF, 1, mavlink.PANODOCK_MISSION_STATE_HOVER).pack(pad)
    seeds["persons_wrong_key"] = encode_frame(PersonsFrame(1, 3, 99, 40, ()))[0].pack(wrong)
    seeds["persons_unsigned"] = encode_frame(PersonsFrame(1, 4, 99, 40, ()))[0].pack(plain)
    seeds["radio_status_unsigned"] = mavlink.MAVLink_radio_status_message(200, 180, 90, 10, 5, 0, 0).pack(plain)
    seeds["heartbeat_signed"] = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(pad)
    bad = bytearray(seeds["pad_status"])
    bad[12] ^= 0x55
    seeds["pad_status_bad_crc"] = bytes(bad)
    seeds["two_frames_one_datagram"] = seeds["persons_1_part0"] + seeds["pad_status"]
    return seeds


def param_message_seeds() -> dict[str, bytes]:
    gcs = _encoder(255, 190, None)
    real32, int32 = 9, 6
    return {
        "request_list": mavlink.MAVLink_param_request_list_message(1, 191).pack(gcs),
        "request_read_name": mavlink.MAVLink_param_request_read_message(1, 191, b"PDA_R_SCAN", -1).pack(gcs),
        "request_read_index": mavlink.MAVLink_param_request_read_message(1, 191, b"", 3).pack(gcs),
        "set_float": mavlink.MAVLink_param_set_message(1, 191, b"PDA_ALPHA", 1.5, real32).pack(gcs),
        "set_int_bytewise": mavlink.MAVLink_param_set_message(1, 191, b"PDA_PAD_ID", 2.802596928649634e-45,
                                                              int32).pack(gcs),
        "set_out_of_range": mavlink.MAVLink_param_set_message(1, 191, b"PDA_R_SCAN", 99.0, real32).pack(gcs),
        "set_nan": mavlink.MAVLink_param_set_message(1, 191, b"PDA_R_SCAN", float("nan"), real32).pack(gcs),
        "set_16_chars": mavlink.MAVLink_param_set_message(0, 0, b"PDA_OFFB_BACKOFF", 2.0, real32).pack(gcs),
        "set_unknown": mavlink.MAVLink_param_set_message(1, 191, b"PDA_NOPE", 1.0, real32).pack(gcs),
    }


TEXT_SEEDS: dict[str, str] = {
    "params/good.json": json.dumps({"format": "panodock-params/1", "unit": "air",
                                    "params": {"PDA_R_SCAN": 3.5, "PDA_PAD_ID": 2, "PDA_ALPHA": 1.5}}, indent=2),
    "params/wrong_unit.json": json.dumps({"format": "panodock-params/1", "unit": "ground", "params": {}}),
    "params/out_of_range.json": json.dumps({"format": "panodock-params/1", "unit": "air",
                                            "params": {"PDA_R_SCAN": 1e9, "PDA_PAD_ID": 2.5, "PDA_X": 1}}),
    "params/torn.json": '{"format": "panodock-params/1", "unit": "air", "params": {"PDA_R_SC',
    "waypoints/local.csv": "north,east,down\n3,0,-2.5\n3,3,-3\n# back\n0,0,-2.5\n",
    "waypoints/local.plan": json.dumps({"fileType": "Plan", "mission": {"items": [
        {"command": 16, "frame": 1, "params": [0, 0, 0, 0, 3.0, 0.0, -2.5]},
        {"command": 22, "frame": 1, "params": [0, 0, 0, 0, 0, 0, -2.5]},
        {"command": 16, "frame": 7, "params": [0, 0, 0, 0, 0.0, 3.0, -3.0]}]}}),
    "waypoints/global.plan": json.dumps({"mission": {"items": [{"command": 16, "frame": 3,
                                                                "params": [0, 0, 0, 0, 47.1, 8.5, 20]}]}}),
    "scenarios/minimal.json": json.dumps({"name": "minimal"}),
    "scenarios/full.json": json.dumps({
        "name": "full", "description": "every key", "duration_s": 60, "params": {"PDA_HOVER_TMO": 10},
        "people": [{"id": 1, "start_on": "HOVER", "path": [[0, 2.0, 0.5], [4, 6.0, 2.0]]}],
        "events": [{"action": "pad_silent", "start_on": "PRELANDING", "t": 0, "duration_s": 3},
                   {"action": "battery", "t": 5, "value": 0.15}],
        "perception": {"miss_rate": 0.05, "distance_noise": 0.05}, "battery": 1.0,
        "waypoints": [[3, 0, -2.5]], "expect": {"outcome": "landed", "touchdown": "pad"}}),
    "datasets/labels.txt": "0 0.5 0.5 0.1 0.2\n0 0.25 0.75 0.05 0.1 0.9\n# comment\n0 0.1 0.1 0.2 0.1 0.2 0.2\n",
    "datasets/trajectories.csv": "t,id,x,y\n0.0,1,1.5,0.0\n0.1,1,1.6,0.1\n0.1,2,-2.0,3.0\n",
    "datasets/trajectories_noheader.csv": "0.0,1,1.5,0.0\n0.5,1,1.0,0.5\n",
    "datasets/distances.csv": "recording,frame,t,track_id,cx,cy,w,h,distance\nr1,0,0.000000,1,0.5,0.5,0.1,0.2,2.5\n",
    "datasets/coco.json": json.dumps({
        "images": [{"id": 1, "file_name": "a.jpg", "width": 640, "height": 640}],
        "annotations": [{"id": 1, "image_id": 1, "category_id": 1, "bbox": [100, 100, 40, 80], "track_id": 3}],
        "categories": [{"id": 1, "name": "person"}]}),
    "event_logs/flight.jsonl": "\n".join(json.dumps(r, sort_keys=True) for r in [
        {"event": "links_started", "t": 0.0},
        {"event": "start", "pad_position": [0.0, 0.0, 0.0], "t": 0.1},
        {"event": "transition", "from": "INIT", "to": "TAKEOFF", "reason": "armed", "cause": "armed", "t": 6.0,
         "data": {}},
        {"event": "command", "kind": "arm", "reason": "in OFFBOARD", "t": 5.0},
        {"event": "command_result", "kind": "arm", "accepted": True, "detail": "accepted", "t": 5.1},
        {"event": "transition", "from": "TAKEOFF", "to": "HOLD", "reason": "feed unknown", "t": 9.0, "data": {}},
    ]) + '\n{"event": "transi',
}


def main() -> None:
    for folder, seeds in (("pad_link", pad_link_seeds()), ("param_messages", param_message_seeds())):
        (HERE / folder).mkdir(exist_ok=True)
        for name, data in seeds.items():
            (HERE / folder / f"{name}.hex").write_text(data.hex() + "\n")
    for rel, text in TEXT_SEEDS.items():
        path = HERE / rel
        path.parent.mkdir(exist_ok=True)
        path.write_text(text + ("" if text.endswith("\n") else "\n"))


if __name__ == "__main__":
    main()
