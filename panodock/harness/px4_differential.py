"""One scripted MAVLink client flown against real PX4 SITL and against the simulated PX4, so the
simulated one is held to the real one (``PANODOCK_FCU=px4-sitl pytest
sitl_tests/test_px4_differential.py``, which writes ``docs/px4_differential.md``).

The script is what a companion does, written with plain pymavlink (not the air unit): wait for the
heartbeat, request streams, one setpoint then OFFBOARD, arm until pre-arm passes, climb to 2.5 m on
a position setpoint, hover 6 s, descend on a downward velocity setpoint until PX4's land detector
says landed, and wait for the auto-disarm. It records when each thing happened (from the first
heartbeat), every COMMAND_ACK, and the position estimate's error against the vehicle's true state
(SIH's HIL_STATE_QUATERNION for PX4, the model's truth for the simulated one).

:func:`compare` puts the two timelines side by side with a stated tolerance per quantity.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

from pymavlink import mavutil

from panodock.px4 import LANDED_STATE_IN_AIR, LANDED_STATE_ON_GROUND, MAIN_OFFBOARD, split_custom_mode

COMPANION_COMPID = 191
CLIMB_TO_M = 2.5
REACHED_M = 2.0  # true height that counts as "climbed" (PX4's estimate is off by up to ~0.6 m at boot)
HOVER_S = 6.0
DESCENT_SPEED = 0.7  # m/s, above 1.1 x LNDMC_Z_VEL_MAX (0.25 m/s by default): PX4 sees a commanded descent
POSITION_MASK = 0b0000_1111_1111_1000  # position only, yaw ignored (3576)
DESCENT_MASK = 0b0000_1111_1101_1100  # x, y position + vz velocity, yaw ignored (4060)
Truth = Callable[[], tuple[tuple[float, float, float], tuple[float, float, float]] | None]


@dataclass
class Timeline:
    """What happened when, in seconds after the first heartbeat; ``None``: never happened."""

    vehicle: str
    acks: list[tuple[float, int, int]] = field(default_factory=list)  # (t, command, result)
    offboard_ack_result: int | None = None  # DO_SET_MODE OFFBOARD after ONE setpoint
    offboard_accepted_s: float | None = None
    first_arm_accepted_s: float | None = None
    arm_denials: int = 0
    takeoff_detected_s: float | None = None  # landed_state IN_AIR, after arming
    reached_climb_s: float | None = None  # true height ≥ REACHED_M, after arming
    descent_start_s: float | None = None
    ground_contact_s: float | None = None  # true height < 0.05 m, after the descent started
    land_detected_s: float | None = None  # landed_state ON_GROUND after the descent started
    disarmed_s: float | None = None
    range_valid_on_ground: bool | None = None  # ALTITUDE.bottom_clearance valid from contact to land detected
    boot_z_estimate: float | None = None
    hover_horizontal_error_p95: float | None = None
    hover_vertical_error_max: float | None = None
    ended: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


def _p95(values: list[float]) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(math.ceil(0.95 * len(ordered))) - 1)]


class _Client:
    def __init__(self, url: str, truth: Truth, timeline: Timeline) -> None:
        # no dialect= here: mavutil.set_dialect would switch the whole process's dialect, and every
        # later connection in it would stop understanding the pad's messages
        self.conn = mavutil.mavlink_connection(url, source_system=245, source_component=COMPANION_COMPID)
        self.truth, self.tl = truth, timeline
        self.t0 = 0.0
        self.armed = False
        self.main_mode = 0
        self.landed_state = 0
        self.position: tuple[float, float, float] | None = None
        self.clearance_valid: bool | None = None  # the last ALTITUDE's bottom clearance was a number
        self.target = (1, 1)

    def now(self) -> float:
        return time.monotonic() - self.t0

    def wait_heartbeat(self, timeout_s: float) -> None:
        """Until the autopilot's heartbeat; the client's own heartbeat goes out once a second, so a
        PX4 that answers whoever last sent to it (instances above 9, a ``udpout`` url) hears it."""
        deadline = time.monotonic() + timeout_s
        msg = None
        while msg is None and time.monotonic() < deadline:
            self.conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                                         mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            msg = self.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0)
            if msg is not None and msg.get_srcComponent() != 1:
                msg = None
        if msg is None:
            raise RuntimeError("no heartbeat from the vehicle")
        self.target = (msg.get_srcSystem(), msg.get_srcComponent())
        self.t0 = time.monotonic()

    def pump(self, duration_s: float = 0.0) -> None:
        end = time.monotonic() + duration_s
        while True:
            msg = self.conn.recv_match(blocking=duration_s > 0, timeout=max(0.0, min(0.02, end - time.monotonic())))
            if msg is not None:
                self._handle(msg)
            elif time.monotonic() >= end:
                return

    def _handle(self, msg) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
            self.armed = bool(msg.base_mode & 128)
            self.main_mode = split_custom_mode(msg.custom_mode)[0]
        elif kind == "EXTENDED_SYS_STATE":
            self.landed_state = msg.landed_state
        elif kind == "ALTITUDE":
            self.clearance_valid = math.isfinite(msg.bottom_clearance)
        elif kind == "LOCAL_POSITION_NED":
            self.position = (msg.x, msg.y, msg.z)
        elif kind == "COMMAND_ACK":
            self.tl.acks.append((round(self.now(), 2), msg.command, msg.result))

    def command(self, command: int, *params: float) -> int | None:
        values = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(*self.target, command, 0, *values)
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            msg = self.conn.recv_match(blocking=True, timeout=0.05)
            if msg is None:
                continue
            self._handle(msg)
            if msg.get_type() == "COMMAND_ACK" and msg.command == command:
                return msg.result
        return None

    def setpoint(self, mask: int, pos: tuple[float, float, float], vel: tuple[float, float, float] = (0, 0, 0)) -> None:
        self.conn.mav.set_position_target_local_ned_send(
            0, *self.target, mavutil.mavlink.MAV_FRAME_LOCAL_NED, mask, *pos, *vel, 0, 0, 0, 0, 0)


def fly_script(url: str, truth: Truth, *, vehicle: str, timeout_s: float = 120.0) -> Timeline:
    """Fly the script against the vehicle at ``url`` and return its timeline."""
    tl = Timeline(vehicle=vehicle)
    c = _Client(url, truth, tl)
    c.wait_heartbeat(30.0)
    m = mavutil.mavlink
    for msg_id, hz in ((32, 20.0), (245, 5.0), (141, 10.0)):
        c.command(m.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)
    c.pump(0.5)
    hold = c.position or (0.0, 0.0, 0.0)
    tl.boot_z_estimate = round(hold[2], 3)
    c.setpoint(POSITION_MASK, hold)
    tl.offboard_ack_result = c.command(m.MAV_CMD_DO_SET_MODE, 1, MAIN_OFFBOARD, 0)
    if tl.offboard_ack_result == m.MAV_RESULT_ACCEPTED:
        tl.offboard_accepted_s = round(c.now(), 2)
    climb = (hold[0], hold[1], hold[2] - CLIMB_TO_M)
    deadline = time.monotonic() + timeout_s
    while not c.armed and time.monotonic() < deadline:
        c.setpoint(POSITION_MASK, hold)
        if c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED:
            tl.first_arm_accepted_s = round(c.now(), 2)
            c.armed = True
        else:
            tl.arm_denials += 1
            c.pump(0.5)
            if c.main_mode != MAIN_OFFBOARD:
                c.command(m.MAV_CMD_DO_SET_MODE, 1, MAIN_OFFBOARD, 0)
    h_err, v_err = [], []
    hover_until = None
    while time.monotonic() < deadline:
        c.setpoint(POSITION_MASK, climb)
        c.pump(0.05)
        sample = truth()
        t = c.now()
        if tl.takeoff_detected_s is None and c.landed_state == LANDED_STATE_IN_AIR:
            tl.takeoff_detected_s = round(t, 2)
        if sample is not None and tl.reached_climb_s is None and -sample[0][2] >= REACHED_M:
            tl.reached_climb_s = round(t, 2)
            hover_until = time.monotonic() + HOVER_S
        if hover_until is not None and sample is not None and c.position is not None:
            h_err.append(math.hypot(c.position[0] - sample[0][0] - hold[0], c.position[1] - sample[0][1] - hold[1]))
            v_err.append(abs(c.position[2] - hold[2] - sample[0][2]))
            if time.monotonic() >= hover_until:
                break
    tl.hover_horizontal_error_p95 = _round(_p95(h_err))
    tl.hover_vertical_error_max = _round(max(v_err) if v_err else None)
    tl.descent_start_s = round(c.now(), 2)
    clearance: list[bool] = []
    while time.monotonic() < deadline:
        c.setpoint(DESCENT_MASK, (hold[0], hold[1], 0.0), (0.0, 0.0, DESCENT_SPEED))
        c.pump(0.05)
        sample, t = truth(), c.now()
        if tl.ground_contact_s is None and sample is not None and -sample[0][2] < 0.05:
            tl.ground_contact_s = round(t, 2)
        if tl.ground_contact_s is not None and tl.land_detected_s is None and c.clearance_valid is not None:
            clearance.append(c.clearance_valid)
        if tl.land_detected_s is None and c.landed_state == LANDED_STATE_ON_GROUND:
            tl.land_detected_s = round(t, 2)
            tl.range_valid_on_ground = sum(clearance) * 2 > len(clearance) if clearance else None
        if tl.land_detected_s is not None and not c.armed:
            tl.disarmed_s = round(t, 2)
            tl.ended = "disarmed"
            break
    else:
        tl.ended = "timed out"
    c.conn.close()
    return tl


def _round(value: float | None) -> float | None:
    return None if value is None else round(value, 3)


# quantity -> (how it is compared, tolerance); "abs": |sim - px4| <= tol; "rel": within tol x px4;
# "max": sim <= px4 + tol (simulated error must not be smaller than the real one by more than tol)
TOLERANCES = {
    "offboard_ack_result_one_setpoint": ("abs", 0.0),  # MAV_RESULT: must be the same
    "offboard_accepted": ("present", None),
    "first_arm_accepted_s": ("abs", 3.0),  # PX4's pre-arm checks pass 2.5-6 s after boot (varies)
    "takeoff_detected_after_arm_s": ("abs", 0.6),  # PX4 1.9-2.1 s over runs (spool-up + ramp thrust)
    "reached_climb_after_arm_s": ("rel", 0.3),  # PX4 5.6-6.6 s over runs; estimate error moves it
    "ground_contact_after_descent_s": ("rel", 0.25),  # PX4 ~3.8 s; the boot z offset moves it
    "land_detected_after_contact_s": ("abs", 1.5),  # PX4 3.3-4.9 s (range invalid), 1.0-1.7 s (valid)
    # COM_DISARM_LAND 2 s; the disarm is seen in the 1 Hz HEARTBEAT of each vehicle, up to 1 s late
    # on either (PX4 2.0-2.6 s, simulated 2.0-2.8 s over runs)
    "disarmed_after_land_detected_s": ("abs", 1.0),
    "hover_horizontal_error_p95": ("abs", 0.3),  # PX4 0.27-0.33 m here (0.4-0.7 m in earlier runs)
    "hover_vertical_error_max": ("abs", 0.6),  # PX4 0.1-0.85 m over runs
}


def derived(tl: Timeline) -> dict[str, float | None]:
    """The quantities compared, from one timeline."""
    def gap(a: float | None, b: float | None) -> float | None:
        return None if a is None or b is None else round(b - a, 2)

    return {
        "offboard_ack_result_one_setpoint": None if tl.offboard_ack_result is None else float(tl.offboard_ack_result),
        "offboard_accepted": None if tl.offboard_accepted_s is None else 1.0,
        "first_arm_accepted_s": tl.first_arm_accepted_s,
        "takeoff_detected_after_arm_s": gap(tl.first_arm_accepted_s, tl.takeoff_detected_s),
        "reached_climb_after_arm_s": gap(tl.first_arm_accepted_s, tl.reached_climb_s),
        "ground_contact_after_descent_s": gap(tl.descent_start_s, tl.ground_contact_s),
        "land_detected_after_contact_s": gap(tl.ground_contact_s, tl.land_detected_s),
        "disarmed_after_land_detected_s": gap(tl.land_detected_s, tl.disarmed_s),
        "hover_horizontal_error_p95": tl.hover_horizontal_error_p95,
        "hover_vertical_error_max": tl.hover_vertical_error_max,
    }


def compare(px4: Timeline, sim: Timeline) -> list[dict]:
    """One row per quantity: PX4's value, the simulated PX4's, the tolerance, and whether it holds."""
    rows = []
    real, simulated = derived(px4), derived(sim)
    for name, (how, tol) in TOLERANCES.items():
        a, b = real[name], simulated[name]
        if a is None or b is None:
            ok = a is None and b is None
        elif how == "present":
            ok = True
        elif how == "rel":
            ok = abs(b - a) <= tol * abs(a)
        else:
            ok = abs(b - a) <= tol
        rows.append({"quantity": name, "px4": a, "simulated": b, "tolerance": _tolerance_text(how, tol), "ok": ok})
    return rows


def _tolerance_text(how: str, tol: float | None) -> str:
    if how == "present":
        return "both"
    if how == "rel":
        return f"±{tol:.0%}"
    return f"±{tol:g}"


def markdown_table(rows: list[dict]) -> str:
    lines = ["| quantity | PX4 SITL | simulated PX4 | tolerance | holds |", "| --- | ---: | ---: | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['quantity']} | {_cell(r['px4'])} | {_cell(r['simulated'])} | {r['tolerance']} | "
                     f"{'yes' if r['ok'] else '**no**'} |")
    return "\n".join(lines) + "\n"


def _cell(value: float | None) -> str:
    return "–" if value is None else f"{value:g}"


def fly_real_px4(instance: int = 0) -> Timeline:
    """The script against a fresh PX4 SITL vehicle (started and stopped here), truth from SIH."""
    from panodock.harness.px4_sitl import TruthFeed, kept_logs_folder, start_instance, stop_instance

    sitl = start_instance(instance)
    feed = TruthFeed(sitl.truth_port)
    try:
        def truth():
            s = feed.latest()
            return None if s is None else (s.position, s.velocity)

        return fly_script(sitl.fcu_url, truth, vehicle="px4-sitl")
    finally:
        feed.close()
        stop_instance(sitl, keep_logs_in=kept_logs_folder())


def fly_simulated_px4(*, seed: int = 0, noise: bool = True, range_valid_on_ground: bool = False) -> Timeline:
    """The script against the simulated PX4 on a UDP socket, in real time, truth from the model.
    ``range_valid_on_ground``: the case of PX4's land detector to fly (see :mod:`.px4.land_detector`;
    which one a PX4 landing is in depends on its height estimate, which is not modelled)."""
    import socket

    from panodock.clock import RealClock
    from panodock.harness.px4.model import Px4Model
    from panodock.harness.px4.vehicle import SimulatedPx4

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    clock = RealClock()
    model = Px4Model(seed=seed, noise=noise, rc_present=False, boot_time=clock.now(),  # SITL has no RC
                     range_valid_on_ground=range_valid_on_ground)
    vehicle = SimulatedPx4(f"udpout:127.0.0.1:{port}", clock=clock, model=model)
    vehicle.start()
    try:
        def truth():
            with vehicle.lock:
                return tuple(vehicle.model.true_position_ned), tuple(vehicle.model.true_velocity_ned)

        return fly_script(f"udpin:127.0.0.1:{port}", truth, vehicle="simulated")
    finally:
        vehicle.stop()
