"""Checks, before the air unit takes control, that its parameters and PX4's can work together (pure)."""

from __future__ import annotations

from collections.abc import Mapping

from air.parameters import cross_parameter_problems

# The PX4 parameters the air unit depends on, and what it assumes when PX4 does not answer.
PX4_PARAMS = ("COM_OF_LOSS_T", "COM_OBL_RC_ACT", "COM_LOW_BAT_ACT", "MPC_LAND_SPEED", "MIS_TAKEOFF_ALT",
              "BAT_LOW_THR", "BAT_CRIT_THR", "COM_DISARM_LAND", "LNDMC_Z_VEL_MAX")

OBL_HOLD = 5
LOW_BAT_LAND = 2
REQUIRED_PX4 = {
    "COM_OBL_RC_ACT": (OBL_HOLD, "PX4 holds on companion loss"),
    "COM_LOW_BAT_ACT": (LOW_BAT_LAND, "PX4's battery failsafe lands where the vehicle is, not on the pad"),
}
"""PX4 parameters the air unit needs at one value (and why), and sets (PARAM_SET, logged) before
flying when PX4 reports another:

* COM_OBL_RC_ACT 5 (Hold) makes PX4 hold where it is when the companion's setpoints stop, rather
  than its default Position mode (which may fall back to Land) or Land/Return, that would descend
  blind among the people the companion was keeping clear of; a restarted air unit then finds the
  vehicle in Hold and takes the flight back (:mod:`air.flight`).
* COM_LOW_BAT_ACT 2 (Land mode at the critical level): when the battery runs out while people keep
  every landing spot, PX4's failsafe takes over. Return (3, the SITL default) flies home, which is
  the pad, where the people gather, and lands there blind; Land lands where the vehicle waits, at
  the safe height away from the people it was keeping clear of. (Measured on 1,000 runs of the
  realistic world's development seeds: runs with a safety violation 21 with Return, 12 with Land;
  one run unsafe with Land was safe with Return.)"""


def configuration_problems(air: Mapping[str, float | int], px4: Mapping[str, float | int]) -> list[str]:
    """Every reason the configuration cannot fly safely; empty when it can."""
    problems = cross_parameter_problems(air)
    loss_t = px4.get("COM_OF_LOSS_T")
    if loss_t is None:
        problems.append("PX4 did not report COM_OF_LOSS_T: cannot check the setpoint rate against it")
    else:
        period = 1.0 / air["PDA_SP_RATE"]
        if period * 3 > loss_t:
            problems.append(f"setpoint period {period * 1000:.0f} ms (PDA_SP_RATE {air['PDA_SP_RATE']:g} Hz) "
                            f"leaves less than 3 setpoints per COM_OF_LOSS_T {loss_t:g} s: one late "
                            "setpoint would trigger PX4's offboard-loss failsafe")
    obl = px4.get("COM_OBL_RC_ACT")
    if obl is None:
        problems.append("PX4 did not report COM_OBL_RC_ACT: cannot check that losing the companion makes it hold")
    elif int(obl) != OBL_HOLD:
        problems.append(f"COM_OBL_RC_ACT is {int(obl)}, not {OBL_HOLD} (Hold): on companion loss PX4 would not hold "
                        "where it is but act on its own (Position, Land or Return can descend blind among people); "
                        f"set COM_OBL_RC_ACT to {OBL_HOLD}")
    low_bat = px4.get("COM_LOW_BAT_ACT")
    if low_bat is not None and int(low_bat) != LOW_BAT_LAND:
        problems.append(f"COM_LOW_BAT_ACT is {int(low_bat)}, not {LOW_BAT_LAND} (Land): at the critical battery level "
                        "PX4 would not land where the vehicle waits (Return flies to the pad, where the people are, "
                        f"and lands there blind); set COM_LOW_BAT_ACT to {LOW_BAT_LAND}")
    land_speed = px4.get("MPC_LAND_SPEED")
    if land_speed is not None and air["PDA_DESC_SPEED"] > 2.0 * float(land_speed):
        problems.append(f"PDA_DESC_SPEED {air['PDA_DESC_SPEED']:g} m/s is more than twice PX4's "
                        f"MPC_LAND_SPEED {land_speed:g} m/s")
    return problems
