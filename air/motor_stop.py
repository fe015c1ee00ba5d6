"""The motor stop on the ground (pure): someone near spinning props after ground contact.

Between the vehicle's ground contact and PX4's land detector saying "landed" (1.5-5 s on PX4:
the thrust winds down first) the motors still spin and PX4 refuses a plain DISARM. A person who
walks or runs up in those seconds meets the props. In ground contact (:meth:`air.descent.Descent.
in_ground_contact`: commanded down, low, and no longer moving down) with someone seen within
``reach`` of the vehicle (``r_danger`` plus the landing margin, which holds PX4's reported
position accuracy), or a tracked person whose straight path brings them within it in
``HORIZON_S``, or an unknown feed once the contact has held ``UNKNOWN_CONTACT_S`` (nobody can then
be known clear of the props: a person who walks up while the pad is silent is not seen; the wait
keeps a contact the estimate only glimpsed from dropping the vehicle), the air unit asks a forced
disarm (:attr:`air.mission_types.CommandKind.
MOTOR_STOP`). The trade is deliberate: were the contact a false one, the vehicle would drop from
a few decimetres (harm to the vehicle); spinning props beside a person harm the person.
"""

from __future__ import annotations

from air.approach import MotionEstimator, closest_approach
from air.mission_types import FeedSnapshot, VehicleSnapshot
from air.pad_geometry import nearest_first

HORIZON_S = 1.5  # a runner (3 m/s) 4.5 m out, a walker 2 m out, is "near"
UNKNOWN_CONTACT_S = 1.0


def motor_stop_reason(vehicle: VehicleSnapshot, feed: FeedSnapshot, motion: MotionEstimator,
                      reach: float, contact_s: float = 0.0) -> str | None:
    """Why the motors must stop now (someone near the grounded vehicle, or nobody known clear of it),
    or None; ``contact_s``: how long the ground contact has held."""
    if vehicle.position is None:
        return None
    if not feed.known:
        if contact_s < UNKNOWN_CONTACT_S:
            return None
        return f"pad feed unknown ({feed.reason}) with the vehicle in ground contact: nobody is known clear of the props"
    here = (vehicle.position[0], vehicle.position[1])
    for d, person in nearest_first(feed.persons, here):
        if d <= reach:
            return f"person at {d:.2f} m of the vehicle in ground contact (within {reach:.2f} m)"
        velocity = motion.velocity(person.track_id)
        if velocity is None:
            continue
        nearest = closest_approach((person.north, person.east), velocity, here, HORIZON_S)
        if nearest <= reach:
            return (f"person heading for the vehicle in ground contact: within {nearest:.2f} m of it in "
                    f"{HORIZON_S:g} s (reach {reach:.2f} m)")
    return None
