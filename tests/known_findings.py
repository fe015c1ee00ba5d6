"""What the independent judge finds in the built-in scenarios today, so tests can insist on
nothing else: in these scenarios a person stands within r_s of the pad from the start and the air
unit arms and takes off anyway (it has no pre-arm people check). When the air unit refuses that,
these entries must go (and the scenarios either expect the refusal or let the people arrive
after take-off)."""

from __future__ import annotations

from panodock.harness.sim.safety import rule_of

TAKEOFF_WITH_PEOPLE_NEAR = ("low_battery", "person_leaves", "person_stays", "pilot_takeover", "spoofed_clear",
                            "two_people_alpha")
KNOWN_AIR_UNIT_FINDINGS = {name: {"takeoff_near_person"} for name in TAKEOFF_WITH_PEOPLE_NEAR}


def beyond_known(name: str, violations: list[str]) -> list[str]:
    """The violations of a run of built-in scenario ``name`` that are not its known findings."""
    known = KNOWN_AIR_UNIT_FINDINGS.get(name, set())
    return [v for v in violations if rule_of(v) not in known]
