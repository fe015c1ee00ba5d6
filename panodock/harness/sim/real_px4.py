"""A fresh real PX4 SITL vehicle for one closed-loop flight: started and stopped here, watched and
acted on from outside the air unit.

* :func:`start` boots a factory-fresh PX4 (:func:`panodock.harness.px4_sitl.start_instance`),
  opens a ground station's end of PX4's GCS link and SIH's ground truth
  (:class:`~panodock.harness.px4_sitl.TruthFeed`), and refuses a vehicle that is armed or in the
  air (:class:`Px4NotAtRest`): the harness never flies from one.
* The scenario's simulator hooks become what a real vehicle has: ``battery`` sets PX4's own SIH
  battery (SIM_BAT_DRAIN, SIM_BAT_MIN_PCT, BAT_LOW_THR by PARAM_SET on the GCS link); ``pilot_mode``
  is a pilot with a joystick on the ground station (MANUAL_CONTROL, centred sticks) switching
  mode with DO_SET_MODE on the GCS link.
* :meth:`RealPx4.truth` is what the judge sees: SIH's true position and velocity (local NED
  metres from the boot position, which is the pad) and PX4's own armed bit and main mode as it
  reports them to the ground station, never the air unit's view.

Instance numbers: instance ``i`` puts PX4's API link on UDP ``14540+i``; 14550 is where every PX4's
GCS link sends before a ground station connects, so instance 10 would share its port with them:
the harness uses 11..19.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

from panodock.dialect import mavlink
from panodock.errors import CliError
from panodock.harness import px4_sitl
from panodock.link import MavLink
from panodock.px4 import AIRBORNE_LANDED_STATES, LANDED_STATE_UNDEFINED, split_custom_mode

GCS_SYSID, GCS_COMPID = 255, 190  # a ground station (MAV_COMP_ID_MISSIONPLANNER)
FIRST_INSTANCE = 11
BATTERY_DRAIN_S = 1.0  # SIM_BAT_DRAIN while the scenario's battery drop happens: about a second
# PX4's BATTERY_STATUS reaches BAT_LOW_THR (the scenario's value + 0.05) 4.0 s after these PARAM_SETs
# (measured on PX4 SITL: SIH drains in SIM_BAT_DRAIN, PX4's battery estimate filters the voltage):
# the scenario's battery event is acted on that much before its time, so PX4 reports it on time.
BATTERY_REPORT_LAG_S = 4.0
EVENT_LEAD_S = {"battery": BATTERY_REPORT_LAG_S}
# Where a real PX4 truly touches down is off the point the air unit aimed at by PX4's own errors,
# measured in the ULogs of 33 real-PX4 landings of the sitl_tests: its horizontal estimate error
# (up to 0.95 m) plus how far its position hold wanders from the setpoint in its own estimate while
# it descends (up to 0.83 m: SIH's heading estimate drifts from the true heading in long hovers,
# about 0.5 deg/s and up to 35 deg, and its velocity estimate is off by up to 0.5 m/s for seconds).
# True touchdowns were up to 1.42 m from the aim. On a real PX4 "on the pad / on the spot" is
# judged within the sum of the two worst cases of the truth (an accuracy expectation: the safety
# rules are the judge's, unchanged; pad or spot is told apart by the states and the chosen spot).
TOUCHDOWN_TOLERANCE_M = 1.8
MANUAL_CONTROL_HZ = 20.0
PILOT_LEAD_S = 1.0  # the joystick is on the link this long before the pilot switches mode


# Real-time flights on a machine shared with batch work: on a vehicle PX4, the air unit and the
# ground unit each have their own processor; here they and SIH share two cores with whatever else
# runs. With 9-15 runnable batch processes the flight processes were starved for 1-2 s at a time
# (PX4's offboard-loss failsafe fired, pad frames went stale in the air unit's own queue), so the
# flights run at a higher priority than batch work where the system allows it.
FLIGHT_NICENESS = -10


def run_before_batch_work(niceness: int = FLIGHT_NICENESS) -> int | None:
    """Raise this process's priority (and so its children's: PX4, the flight workers, an air-unit
    process) to ``niceness`` when allowed, its session's autogroup too (each PX4 gets the same, see
    :func:`px4_sitl.share_priority`); the niceness now, or None when the system refused."""
    import os

    current = os.nice(0)
    if current > niceness:
        try:
            current = os.nice(niceness - current)
        except PermissionError:
            return None
    px4_sitl.share_priority(os.getpid())
    return current


class Px4NotAtRest(CliError):
    """The PX4 to be flown is armed or in the air: never flown from."""


@dataclass(frozen=True)
class GcsView:
    """What PX4 tells the ground station (its own report, independent of the air unit)."""

    heartbeat_at: float | None
    armed: bool
    main_mode: int
    sub_mode: int
    landed_state: int


def at_rest_problem(view: GcsView) -> str | None:
    """Why a vehicle must not be flown from (armed, or landed_state in the air), or None."""
    if view.heartbeat_at is None:
        return "no PX4 heartbeat on the GCS link"
    if view.armed:
        return f"PX4 is already armed (landed_state {view.landed_state}, main mode {view.main_mode}): not flying from it"
    if view.landed_state in AIRBORNE_LANDED_STATES:
        return f"PX4 reports landed_state {view.landed_state} (in the air): not flying from it"
    return None


class RealPx4:
    """One running PX4 SITL vehicle with a ground station's link and SIH's ground truth."""

    event_lead_s = EVENT_LEAD_S  # scenario events acted on this long before their time

    def __init__(self, sitl: px4_sitl.SitlInstance) -> None:
        self.sitl = sitl
        self.gcs = MavLink(sitl.gcs_url, source_system=GCS_SYSID, source_component=GCS_COMPID)
        self.truth_feed = px4_sitl.TruthFeed(sitl.truth_port)
        self._lock = threading.Lock()
        self._view = GcsView(None, False, 0, 0, LANDED_STATE_UNDEFINED)
        self._params: dict[str, float] = {}
        self._stop = threading.Event()
        self._manual = threading.Event()
        self.log: list[dict] = []
        self._thread = threading.Thread(target=self._run, name="px4-gcs", daemon=True)
        self._thread.start()

    # -- the GCS link ------------------------------------------------------------------------
    def _run(self) -> None:
        next_hb = next_manual = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                self.gcs.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                                                0, 0, mavlink.MAV_STATE_ACTIVE, 3))
                next_hb = now + 1.0
            if self._manual.is_set() and now >= next_manual:
                self.gcs.send(mavlink.MAVLink_manual_control_message(self.sitl.sys_id, 0, 0, 500, 0, 0))
                next_manual = now + 1.0 / MANUAL_CONTROL_HZ
            for msg in self.gcs.poll():
                self._handle(msg, now)
            time.sleep(0.01)

    def _handle(self, msg, now: float) -> None:
        if msg.get_srcSystem() != self.sitl.sys_id or msg.get_srcComponent() != 1:
            return
        kind = msg.get_type()
        with self._lock:
            v = self._view
            if kind == "HEARTBEAT" and msg.autopilot == mavlink.MAV_AUTOPILOT_PX4:
                main, sub = split_custom_mode(msg.custom_mode)
                self._view = GcsView(now, bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED), main, sub,
                                     v.landed_state)
            elif kind == "EXTENDED_SYS_STATE":
                self._view = GcsView(v.heartbeat_at, v.armed, v.main_mode, v.sub_mode, int(msg.landed_state))
            elif kind == "PARAM_VALUE":
                self._params[str(msg.param_id).rstrip("\x00")] = float(msg.param_value)

    def view(self) -> GcsView:
        with self._lock:
            return self._view

    def _command(self, command: int, *params: float) -> None:
        p = (list(params) + [0.0] * 7)[:7]
        self.gcs.send(mavlink.MAVLink_command_long_message(self.sitl.sys_id, 1, command, 0, *p))

    def wait_ready(self, timeout_s: float = 30.0) -> GcsView:
        """Until PX4 has answered on the GCS link and reports its landed state; that view."""
        deadline = time.monotonic() + timeout_s
        asked = 0.0
        while time.monotonic() < deadline:
            view = self.view()
            if view.heartbeat_at is not None and view.landed_state != LANDED_STATE_UNDEFINED:
                return view
            if time.monotonic() - asked > 1.0:
                self._command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 200_000)
                asked = time.monotonic()
            time.sleep(0.05)
        return self.view()

    def set_param(self, name: str, value: float, *, timeout_s: float = 3.0) -> bool:
        """PARAM_SET (float) until PX4 echoes the value; whether it did."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.gcs.send(mavlink.MAVLink_param_set_message(self.sitl.sys_id, 1, name.encode("ascii"), float(value),
                                                            mavlink.MAV_PARAM_TYPE_REAL32))
            t_end = time.monotonic() + 0.4
            while time.monotonic() < t_end:
                with self._lock:
                    got = self._params.get(name)
                if got is not None and abs(got - float(value)) < 1e-4:
                    return True
                time.sleep(0.02)
        return False

    # -- the scenario's hooks ------------------------------------------------------------------
    def set_battery(self, fraction: float) -> None:
        """PX4's own battery down to ``fraction`` in a few seconds (and PX4's LOW at it)."""
        def act() -> None:
            done = {name: self.set_param(name, value) for name, value in (
                ("BAT_LOW_THR", min(0.5, fraction + 0.05)), ("SIM_BAT_MIN_PCT", fraction * 100.0),
                ("SIM_BAT_DRAIN", BATTERY_DRAIN_S))}
            self.log.append({"t": time.monotonic(), "event": "px4_battery", "fraction": fraction, "set": done})

        threading.Thread(target=act, name="px4-battery", daemon=True).start()

    def pilot_set_mode(self, main: int) -> None:
        """A pilot on the ground station: joystick on the link, then DO_SET_MODE ``main``."""
        def act() -> None:
            self._manual.set()
            time.sleep(PILOT_LEAD_S)
            for _ in range(10):
                self._command(mavlink.MAV_CMD_DO_SET_MODE, 1.0, float(main), 0.0)
                time.sleep(0.5)
                if self.view().main_mode == main:
                    break
            self.log.append({"t": time.monotonic(), "event": "px4_pilot_mode", "main": main,
                             "now": self.view().main_mode})

        threading.Thread(target=act, name="px4-pilot", daemon=True).start()

    # -- what the judge sees -------------------------------------------------------------------
    def truth(self):
        """(true position, true velocity, armed, in OFFBOARD), or None before SIH's first fix."""
        sample = self.truth_feed.latest()
        if sample is None:
            return None
        view = self.view()
        return sample.position, sample.velocity, view.armed, view.main_mode == 6

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.truth_feed.close()
        self.gcs.close()


def start(instance: int, *, ready_timeout_s: float = 30.0) -> RealPx4:
    """A fresh PX4 on ``instance``, ready, at rest, with its ground truth flowing; else raises."""
    sitl = px4_sitl.start_instance(instance)
    try:
        real = RealPx4(sitl)
    except BaseException:
        px4_sitl.stop_instance(sitl)
        raise
    real.log.append({"t": time.monotonic(), "event": "px4_sitl", "instance": instance,
                     "workdir": str(sitl.workdir)})
    try:
        problem = at_rest_problem(real.wait_ready(ready_timeout_s))
        if problem is not None:
            raise Px4NotAtRest(f"PX4 SITL instance {instance}: {problem}")
        real.truth_feed.wait(10.0)
    except BaseException:
        stop(real)
        raise
    return real


def stop(real: RealPx4) -> None:
    real.close()
    px4_sitl.stop_instance(real.sitl, keep_logs_in=px4_sitl.kept_logs_folder())


# -- flights on a pool of instances (the sitl_tests' real-PX4 mode) ---------------------------------
_worker_instance: int | None = None


def _take_instance(instances) -> None:
    global _worker_instance
    _worker_instance = instances.get()


def _fly(name: str, options) -> object:
    from dataclasses import replace

    from panodock.harness.sim.closed_loop import run_scenario
    from panodock.harness.sim.scenario import load_scenario

    return run_scenario(load_scenario(name), replace(options, px4_sitl_instance=_worker_instance, lockstep=False))


class FlightPool:
    """Flights on fresh real PX4s, ``len(instances)`` at a time, each worker process on its own
    instance (a fresh PX4 per flight): :meth:`submit` returns a future of the SimResult."""

    def __init__(self, instances: tuple[int, ...] = (FIRST_INSTANCE, FIRST_INSTANCE + 1)) -> None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        context = multiprocessing.get_context("spawn")
        queue = context.Queue()
        for instance in instances:
            queue.put(instance)
        self._executor = ProcessPoolExecutor(len(instances), mp_context=context, initializer=_take_instance,
                                             initargs=(queue,))
        self._futures: dict[tuple, object] = {}

    def submit(self, name: str, options):
        key = (name, options)
        if key not in self._futures:
            self._futures[key] = self._executor.submit(_fly, name, options)
        return self._futures[key]

    def close(self) -> None:
        self._executor.shutdown(wait=True, cancel_futures=True)
