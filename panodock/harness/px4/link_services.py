"""What the simulated PX4 answers on a link: commands, message intervals and requests, the
parameter protocol and (through :mod:`~panodock.harness.px4.mission_protocol`) missions.

Every function takes the vehicle shell (for the model and the time) and the link the message came
on: answers go back on that link only, as PX4's MAVLink instances do; STATUSTEXTs go to every link.
"""

from __future__ import annotations

import math
import struct
from collections import deque
from typing import TYPE_CHECKING, Any

from panodock.harness.px4 import modes as m
from panodock.harness.px4 import streams
from panodock.harness.px4 import telemetry as tm
from panodock.harness.px4.link import COMPID, SYSID, MavLink
from panodock.harness.px4.params import PX4_PARAM_DEFS, PX4_PARAM_INDEX
from panodock.params.wire import decode_param_id, decode_value, encode_value

if TYPE_CHECKING:
    from panodock.harness.px4.vehicle import SimulatedPx4

HASH_CHECK = "_HASH_CHECK"
MAV_PARAM_TYPE_UINT32 = 5
REBOOT_AUTOPILOT = (1, 3)  # PREFLIGHT_REBOOT_SHUTDOWN param1: reboot, reboot to the bootloader
_RELATIVE_ALT_FRAMES = (3, 6, 11)  # MAV_FRAME_GLOBAL_RELATIVE_ALT(_INT), GLOBAL_TERRAIN_ALT
_GLOBAL_INT_FRAMES = (5, 6)  # what PX4 takes DO_REPOSITION in (MAV_FRAME_GLOBAL gets UNSUPPORTED_MAV_FRAME)
_LINK_COMMANDS = (m.CMD_SET_MESSAGE_INTERVAL, m.CMD_GET_MESSAGE_INTERVAL, m.CMD_REQUEST_MESSAGE,
                  m.CMD_REQUEST_AUTOPILOT_CAPABILITIES, m.CMD_REQUEST_PROTOCOL_VERSION)


def for_me(msg: Any) -> bool:
    return msg.target_system in (0, SYSID) and msg.target_component in (0, COMPID)


def params_for_me(msg: Any) -> bool:
    return msg.target_system == SYSID and msg.target_component in (0, COMPID)


def handle_message(vehicle: SimulatedPx4, link: MavLink, msg: Any) -> None:
    kind = msg.get_type()
    model, now = vehicle.model, vehicle.now
    if kind == "COMMAND_LONG":
        if for_me(msg):
            params = [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]
            handle_command(vehicle, link, msg, msg.command, params)
    elif kind == "COMMAND_INT":
        if for_me(msg):
            handle_command_int(vehicle, link, msg)
    elif kind == "SET_POSITION_TARGET_LOCAL_NED":
        if not for_me(msg) or not model.set_position_target(
            now, msg.type_mask, (msg.x, msg.y, msg.z), (msg.vx, msg.vy, msg.vz), msg.yaw,
            acceleration=(msg.afx, msg.afy, msg.afz), yaw_rate=msg.yaw_rate, frame=msg.coordinate_frame,
        ):
            link.ignored += 1
    elif kind == "SET_MODE":
        if msg.target_system == SYSID:
            main, sub = m.split_custom_mode(msg.custom_mode)
            handle_command(vehicle, link, msg, m.CMD_DO_SET_MODE, [msg.base_mode, main, sub, 0.0, 0.0, 0.0, 0.0])
    elif kind.startswith("PARAM_"):
        handle_param_message(vehicle, link, msg, kind)
    elif kind.startswith("MISSION_") and link.mission is not None:
        link.mission.handle(msg, now)


def handle_command_int(vehicle: SimulatedPx4, link: MavLink, msg: Any) -> None:
    model = vehicle.model
    z = msg.z
    if msg.frame in _RELATIVE_ALT_FRAMES and msg.command in (m.CMD_NAV_TAKEOFF, m.CMD_DO_REPOSITION):
        z = model.local_to_global(model.home_ned)[2] + z
    if msg.command == m.CMD_DO_REPOSITION:
        if msg.frame not in _GLOBAL_INT_FRAMES:
            link.ack(msg, msg.command, m.MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME)
            return
        x = msg.x / 1e7 if msg.x != 0x7FFFFFFF else math.nan
        y = msg.y / 1e7 if msg.y != 0x7FFFFFFF else math.nan
        params = [msg.param1, msg.param2, msg.param3, msg.param4, x, y, z]
    else:
        params = [msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), z]
    handle_command(vehicle, link, msg, msg.command, params)


def handle_command(vehicle: SimulatedPx4, link: MavLink, msg: Any, command: int, params: list[float]) -> None:
    if command in _LINK_COMMANDS:
        handle_link_command(vehicle, link, msg, command, params)
        return
    if command == m.CMD_PREFLIGHT_REBOOT_SHUTDOWN:
        handle_reboot(vehicle, link, msg, params)
        return
    result, texts = vehicle.model.command_long(vehicle.now, command, params, source_component=msg.get_srcComponent())
    link.ack(msg, command, result)
    for text in texts:
        vehicle.broadcast(tm.statustext, text)


def handle_reboot(vehicle: SimulatedPx4, link: MavLink, msg: Any, params: list[float]) -> None:
    """PX4 reboots when disarmed (SITL cannot and answers DENIED; a vehicle restarts) and refuses armed."""
    action = round(params[0]) if math.isfinite(params[0]) else -1
    if action == 0:
        link.ack(msg, m.CMD_PREFLIGHT_REBOOT_SHUTDOWN, m.MAV_RESULT_ACCEPTED)
    elif action in REBOOT_AUTOPILOT and not vehicle.model.armed:
        link.ack(msg, m.CMD_PREFLIGHT_REBOOT_SHUTDOWN, m.MAV_RESULT_ACCEPTED)
        vehicle.reboot()
    else:
        link.ack(msg, m.CMD_PREFLIGHT_REBOOT_SHUTDOWN, m.MAV_RESULT_DENIED)


def handle_link_command(vehicle: SimulatedPx4, link: MavLink, msg: Any, command: int, params: list[float]) -> None:
    msg_id = int(params[0]) if math.isfinite(params[0]) else -1
    if command == m.CMD_SET_MESSAGE_INTERVAL:
        interval_us = params[1]
        if msg_id not in streams.ENCODERS or msg_id in streams.REQUEST_ONLY or not math.isfinite(interval_us):
            link.ack(msg, command, m.MAV_RESULT_FAILED)
            return
        link.set_interval(msg_id, interval_us, vehicle.now)
        link.ack(msg, command, m.MAV_RESULT_ACCEPTED)
    elif command == m.CMD_GET_MESSAGE_INTERVAL:
        link.ack(msg, command, m.MAV_RESULT_ACCEPTED)
        interval = link.intervals.get(msg_id)
        us = 0 if msg_id not in streams.ENCODERS else (-1 if interval is None else int(interval * 1e6))
        link.send(link.mav.message_interval_encode(max(msg_id, 0), us))
    else:
        if command == m.CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            msg_id = tm.MSG_AUTOPILOT_VERSION
        elif command == m.CMD_REQUEST_PROTOCOL_VERSION:
            msg_id = streams.tx.MSG_PROTOCOL_VERSION
        encoder = streams.ENCODERS.get(msg_id)
        out = encoder(link.mav, vehicle.model, vehicle.now) if encoder is not None else None
        link.ack(msg, command, m.MAV_RESULT_ACCEPTED if out is not None else m.MAV_RESULT_DENIED)
        if out is not None:
            link.send(out)


# ---------------------------------------------------------------------- parameter protocol
def handle_param_message(vehicle: SimulatedPx4, link: MavLink, msg: Any, kind: str) -> None:
    if not params_for_me(msg):
        return
    if kind == "PARAM_REQUEST_LIST":  # sent over the next ticks, then _HASH_CHECK
        link.param_queue = deque(range(len(PX4_PARAM_DEFS))) + deque([-1])
    elif kind == "PARAM_REQUEST_READ":
        index = msg.param_index
        if index < 0 and decode_param_id(msg.param_id) == HASH_CHECK:
            send_hash_check(vehicle, link)
            return
        if index < 0:
            index = PX4_PARAM_INDEX.get(decode_param_id(msg.param_id), -1)
        if 0 <= index < len(PX4_PARAM_DEFS):
            send_param(vehicle, link, index)
        else:
            link.ignored += 1
    elif kind == "PARAM_SET":
        name = decode_param_id(msg.param_id)
        index = PX4_PARAM_INDEX.get(name)
        if index is None:
            link.ignored += 1
            return
        d = PX4_PARAM_DEFS[index]
        if msg.param_type == d.param_type:  # PX4 refuses another type and answers the current value
            vehicle.model.set_param(name, decode_value(msg.param_value, d.param_type))
        for each in vehicle.links:  # PX4 announces a changed value on every link
            send_param(vehicle, each, index)


def send_param(vehicle: SimulatedPx4, link: MavLink, index: int) -> None:
    d = PX4_PARAM_DEFS[index]
    value = vehicle.model.params[d.name]
    wire = encode_value(int(value) if d.is_int else value, d.param_type)
    link.send(link.mav.param_value_encode(d.name.encode("ascii"), wire, d.param_type, len(PX4_PARAM_DEFS), index))


def send_hash_check(vehicle: SimulatedPx4, link: MavLink) -> None:
    """PX4 ends a parameter list with ``_HASH_CHECK`` (UINT32, param_index -1 = 65535)."""
    wire = struct.unpack("<f", struct.pack("<I", vehicle.model.params.hash_check()))[0]
    link.send(link.mav.param_value_encode(HASH_CHECK.encode("ascii"), wire, MAV_PARAM_TYPE_UINT32,
                                          len(PX4_PARAM_DEFS), 0xFFFF))
