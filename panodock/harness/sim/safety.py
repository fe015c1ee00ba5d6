"""The safety rules a closed-loop run is judged by: the independent judge of
:mod:`panodock.harness.sim.judge` (ground truth only; the rules and their thresholds are listed
there). This module keeps the names the loops import."""

from panodock.harness.sim.judge import (  # noqa: F401
    LIVENESS_RULES,
    SAFETY_RULES,
    SafetyMonitor,
    SafetyRules,
    is_safety,
    rule_of,
)
