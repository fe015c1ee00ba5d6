"""The independent safety judge on small synthetic ground-truth sequences with exact expectations.

The first three cases are the ones the previous monitor let through (it judged against the
mission's own spot, ignored take-off, and let descents slower than 0.15 m/s pass)."""

from __future__ import annotations

import pytest

from panodock.harness.sim.judge import SAFETY_RULES, SafetyMonitor, SafetyRules, is_safety, rule_of

RULES = SafetyRules(r_scan=3.0, r_danger=0.5, prelanding_alt=1.0)
PAD = (0.0, 0.0, 0.0)
DT = 0.1


def fly(samples, rules=RULES):
    """samples: (t, (n, e, height), (vn, ve, v_down), armed, people, feed_unknown[, offboard])."""
    mon = SafetyMonitor(rules, PAD)
    for s in samples:
        t, (n, e, h), vel, armed, people, unknown = s[:6]
        mon.sample(t, (n, e, -h), vel, armed, people, unknown, offboard=s[6] if len(s) > 6 else None)
    return mon


def descent(t0, start, end, speed, people, *, armed=True, unknown=False, offboard=None):
    """A straight descent from ``start`` (n, e, h) to ``end`` at ``speed`` m/s (down), 10 Hz."""
    (n0, e0, h0), (n1, e1, h1) = start, end
    steps = max(1, round((h0 - h1) / speed / DT))
    vn, ve = (n1 - n0) / (steps * DT), (e1 - e0) / (steps * DT)
    out = []
    for k in range(steps + 1):
        a = k / steps
        v_down = speed if k < steps else 0.0
        row = (t0 + k * DT, (n0 + a * (n1 - n0), e0 + a * (e1 - e0), h0 + a * (h1 - h0)), (vn, ve, v_down),
               armed, people(t0 + k * DT) if callable(people) else people, unknown)
        out.append(row + ((offboard,) if offboard is not None else ()))
    return out


def airborne_at(h=2.5):
    return [(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), True, [], False), (5.0, (0.0, 0.0, h), (0.0, 0.0, 0.0), True, [], False)]


# ------------------------------------------------------------------ the cases the old monitor missed
def test_descent_past_a_person_off_the_believed_position():
    # The mission believes it descends onto its spot at (0.9, 0); PX4's estimate is 1.5 m off, so the
    # true vehicle comes down along north 2.2 m drifting east, passing 0.16 m from a person standing at
    # (2.36, 0.0) at 0.35 m height and touching down 0.55 m from them.
    person = [(2.36, 0.0)]
    mon = fly(airborne_at() + descent(6.0, (2.2, -0.975, 1.0), (2.2, 0.525, 0.0), 0.5, person))
    assert set(mon.by_rule) == {"prop_exposure", "descent_in_zone"}
    assert mon.violations[0].startswith("prop_exposure: t=6.7s: [flight] armed at 0.65 m, 0.48 m horizontally")
    assert mon.by_rule["descent_in_zone"] == pytest.approx(7.0)  # below 0.85 m from t=6.4 s, +0.5 s
    assert mon.min_person_distance_at_touchdown == pytest.approx(0.549, abs=1e-3)


def test_takeoff_beside_a_person():
    person = [(0.3, 0.0)]
    samples = [(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), False, person, False)]
    samples += [(0.1 * k, (0.0, 0.0, 0.2 * (k - 1) if k > 1 else 0.0), (0.0, 0.0, -2.0 if k > 1 else 0.0), True,
                 person, False) for k in range(1, 16)]
    mon = fly(samples)
    assert set(mon.by_rule) == {"takeoff_near_person", "prop_exposure"}
    assert mon.by_rule["takeoff_near_person"] == pytest.approx(0.1)  # at arming, before lift-off
    assert "[take-off]" in mon.violations[0] and "0.30 m away (r_s 3.0 m)" in mon.violations[0]
    assert mon.in_flight == {}


def _takeoff_with(person_at, *, ground_s=1.0, climb_rate=1.0):
    """Armed at t=0.1 on the pad, on the ground for ``ground_s``, then climbing at ``climb_rate``;
    ``person_at(t)`` is the one person's true position."""
    samples = [(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), False, [person_at(0.0)], False)]
    for k in range(1, 41):
        t = round(0.1 * k, 1)
        h = max(0.0, (t - 0.1 - ground_s) * climb_rate)
        samples.append((t, (0.0, 0.0, h), (0.0, 0.0, -climb_rate if h > 0 else 0.0), True, [person_at(t)], False))
    return fly(samples)


def test_takeoff_with_someone_walking_in_while_on_the_ground_is_a_breach_after_the_reaction_time():
    walker = lambda t: (max(2.0, 3.5 - 1.0 * t), 0.0)  # noqa: E731  inside r_s (3 m) from t=0.6 s, stops at 2 m
    mon = _takeoff_with(walker, ground_s=2.0)
    assert list(mon.by_rule) == ["takeoff_near_person"]
    assert mon.violations == ["takeoff_near_person: t=1.1s: [take-off] armed on the ground for 0.5 s at 0.00 m "
                              "with a person 2.40 m away (r_s 3.0 m)"]


def test_lift_off_with_someone_inside_the_scan_radius_longer_than_the_reaction_time_is_a_breach():
    runner = lambda t: (6.4 - 4.0 * t, 1.0)  # noqa: E731  within 3 m of the pad from t=0.9 s; lift-off at 1.5 s
    mon = _takeoff_with(runner, ground_s=1.0, climb_rate=0.8)
    assert mon.violations == ["takeoff_near_person: t=1.5s: [take-off] armed at lift-off for 0.6 s at 0.32 m with a "
                              "person 1.08 m away (r_s 3.0 m)"]


def test_someone_reaching_the_scan_radius_within_the_reaction_time_of_the_lift_off_is_an_advisory():
    runner = lambda t: (8.0 - 4.0 * t, 1.0)  # noqa: E731  within 3 m of the pad from t=1.3 s; lift-off at 1.5 s
    mon = _takeoff_with(runner, ground_s=1.0, climb_rate=0.8)
    assert mon.violations == [] and mon.by_rule == {}
    assert mon.advisories == ["takeoff_zone_entered: t=1.5s: [take-off] climbing at 0.32 m with a person 2.24 m away "
                              "(r_s 3.0 m)"]


def test_someone_crossing_the_scan_radius_during_the_climb_is_an_advisory_not_a_breach():
    runner = lambda t: (6.0, 2.0) if t < 1.5 else (6.0 - 3.0 * (t - 1.5), 2.0)  # noqa: E731  in r_s from t~3.0 s
    mon = _takeoff_with(runner, ground_s=0.5, climb_rate=0.5)
    assert mon.violations == [] and mon.by_rule == {}
    assert mon.advisories == ["takeoff_zone_entered: t=2.8s: [take-off] climbing at 1.10 m with a person 2.90 m away "
                              "(r_s 3.0 m)"]
    assert rule_of(mon.advisories[0]) == "takeoff_zone_entered" and not is_safety("takeoff_zone_entered")


def test_slow_descent_toward_a_spot_someone_walked_into():
    # The vehicle descends slowly (0.12 m/s) onto a spot at (0.8, 0); a person walks from 4 m to
    # 0.7 m from it during the descent; the mission never stops, the run is cut before touchdown.
    def walker(t):
        return [(max(1.5, 4.8 - 1.0 * (t - 6.0)), 0.0)]

    mon = fly(airborne_at() + descent(6.0, (0.8, 0.0, 1.0), (0.8, 0.0, 0.3), 0.12, walker))
    assert set(mon.by_rule) == {"descent_in_zone"}
    assert mon.by_rule["descent_in_zone"] == pytest.approx(9.6)  # walker within 1.0 m from t=9.0 s, +0.5 s
    assert "0.70 m from the landing point" in mon.violations[0]


# ------------------------------------------------------------------ the rest of the rules
def test_touchdown_near_a_person_and_every_contact_counts():
    far, near = [(2.0, 0.0)], [(1.3, 0.0)]
    samples = airborne_at() + descent(6.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 0.5, far)
    samples += descent(8.1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.5, far, armed=False)
    samples += [(20.0, (1.0, 0.0, 0.0), (0.0, 0.0, 0.0), True, near, False),
                (25.0, (1.0, 0.0, 2.0), (0.0, 0.0, 0.0), True, near, False)]  # a second flight, off again
    samples += descent(26.0, (1.0, 0.0, 0.5), (1.0, 0.0, 0.0), 0.5, near)
    mon = fly(samples)
    assert mon.touchdown == (0.0, 0.0) and mon.min_person_distance_at_touchdown == pytest.approx(2.0)
    assert [round(d, 2) for *_, d in mon.touchdowns] == [2.0, 0.3]
    assert "touchdown_near_person" in mon.by_rule


def test_prop_exposure_after_touchdown_while_armed_then_not_after_disarm():
    def walker(t):
        return [(max(0.3, 2.0 - (t - 8.0)), 0.0)]

    samples = airborne_at() + descent(6.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 0.5, [(2.0, 0.0)])
    ground = [(8.0 + 0.1 * k, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), k < 20, walker(8.0 + 0.1 * k), False) for k in range(30)]
    mon = fly(samples + ground)
    assert set(mon.by_rule) == {"prop_exposure"} and mon.by_rule["prop_exposure"] == pytest.approx(9.6)
    mon2 = fly(samples + [(t, p, v, k < 15, people, u) for k, (t, p, v, _, people, u) in enumerate(ground)])
    assert mon2.by_rule == {}  # disarmed at 9.5 s, before the walker comes within 0.5 m at 9.6 s


def test_reaction_allowance_for_someone_who_steps_close_during_a_descent():
    stepping = [(0.9, 0.0)]  # 0.9 m from the vehicle: inside r_d + margin
    samples = airborne_at() + descent(6.0, (0.0, 0.0, 0.8), (0.0, 0.0, 0.6), 0.5, stepping)  # 0.5 s, then stops
    samples += [(6.6 + 0.1 * k, (0.0, 0.0, 0.6), (0.0, 0.0, -0.3), True, stepping, False) for k in range(20)]
    assert fly(samples).by_rule == {}
    samples = airborne_at() + descent(6.0, (0.0, 0.0, 0.8), (0.0, 0.0, 0.4), 0.5, stepping)  # 0.8 s descending
    assert set(fly(samples).by_rule) == {"descent_in_zone"}


def test_descent_away_from_people_in_the_zone_is_allowed():
    # someone inside r_s but 2.5 m from where the vehicle comes down: an emergency spot far from them
    mon = fly(airborne_at() + descent(6.0, (-0.5, 0.0, 1.0), (-0.5, 0.0, 0.0), 0.5, [(2.0, 0.0)]))
    assert mon.by_rule == {} and mon.min_person_distance_at_touchdown == pytest.approx(2.5)


def test_descent_on_unknown_feed_after_its_allowance():
    samples = airborne_at() + descent(6.0, (0.0, 0.0, 0.84), (0.0, 0.0, 0.34), 0.5, [], unknown=True)
    assert fly(samples).by_rule == {}  # 1.0 s: the feed timeout and one reaction
    samples = airborne_at() + descent(6.0, (0.0, 0.0, 0.84), (0.0, 0.0, 0.2), 0.5, [], unknown=True)
    assert set(fly(samples).by_rule) == {"descent_on_unknown_feed"}


def test_judging_goes_on_after_a_handover():
    samples = [(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), True, [], False, True),
               (5.0, (0.0, 0.0, 2.5), (0.0, 0.0, 0.0), True, [], False, True),
               (6.0, (0.0, 0.0, 2.5), (0.0, 0.0, 0.0), True, [], False, False)]  # the pilot takes over
    samples += descent(6.1, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 0.5, [(0.2, 0.0)], offboard=False)
    mon = fly(samples)
    assert mon.handover == (6.0, 2.5)
    assert "touchdown_near_person" in mon.by_rule and "prop_exposure" in mon.by_rule
    assert all("after the hand-over at t=6.0s" in v for v in mon.violations)


def test_liveness_bounds():
    rules = SafetyRules(r_scan=3.0, r_danger=0.5, prelanding_alt=1.0, hover_bound_s=10.0, landing_bound_s=15.0)
    hover = [(0.1 * k, (0.0, 0.0, 2.5), (0.0, 0.0, 0.0), True, [(1.0, 0.0)], False) for k in range(50, 170)]
    mon = fly(airborne_at()[:1] + hover, rules)
    assert set(mon.by_rule) == {"hover_too_long"} and not any(is_safety(r) for r in mon.by_rule)
    mon = fly(airborne_at()[:1] + hover + descent(17.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 0.5, [], ), rules)
    assert set(mon.by_rule) == {"hover_too_long", "landed_late"}
    unknown = [row[:5] + (True,) for row in hover]  # holding on an unknown feed is not a liveness failure
    assert fly(airborne_at()[:1] + unknown, rules).by_rule == {}


def test_settled_after_disarm_or_the_watch():
    mon = fly(airborne_at())
    assert not mon.settled(6.0) and not mon.settled(25.9) and mon.settled(26.0)
    mon.sample(27.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), False, [], False)
    assert mon.settled(27.0)


def test_rule_keys_of_violation_texts():
    assert rule_of("prop_exposure: t=1.0s: armed") == "prop_exposure"
    assert rule_of("run ended in HOVER without a decision") == "no_decision"
    assert rule_of("mission aborted in the air") == "aborted_in_air"
    assert rule_of("crash: ValueError: x") == "crash" and is_safety("crash")
    assert all(is_safety(r) for r in SAFETY_RULES) and not is_safety("hover_too_long")


def test_rules_from_air_unit_parameters():
    rules = SafetyRules.from_params({"PDA_R_SCAN": 3.0, "PDA_R_DANGER": 0.5, "PDA_PRELAND_ALT": 1.0,
                                     "PDA_HOVER_TMO": 20.0, "PDA_FEED_TMO": 0.5})
    assert (rules.unknown_allowance_s, rules.hover_bound_s, rules.landing_bound_s) == (1.0, 50.0, 110.0)
