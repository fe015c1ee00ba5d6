"""The one dwell timer behind the clear dwell, the hover timeout and ground contact."""

from __future__ import annotations

from air.dwell import Dwell


def test_hold_counts_without_a_break_and_a_break_restarts_it() -> None:
    clear = Dwell(1.0)
    assert clear.hold(True, 2.0) == 0.0 and not clear.enough(0.0)
    assert clear.hold(True, 2.75) == 0.75
    assert clear.hold(False, 3.0) is None and not clear.running and not clear.enough(None)
    assert clear.hold(True, 3.25) == 0.0
    assert clear.enough(clear.hold(True, 4.25))  # >= need


def test_a_strict_dwell_needs_more_than_its_time() -> None:
    hover = Dwell(15.0, strict=True)
    hover.start(2.25)
    assert hover.elapsed(17.25) == 15.0 and not hover.enough(hover.elapsed(17.25))
    assert hover.enough(hover.elapsed(17.5))


def test_banked_time_carries_over_to_the_next_spell() -> None:
    hover = Dwell(5.0, strict=True)
    assert hover.elapsed(1.0) is None and hover.banked == 0.0
    hover.start(2.25)
    hover.bank(6.5)
    assert hover.banked == 4.25 and not hover.enough(hover.banked)
    hover.start(7.0)
    assert hover.elapsed(7.0) == 4.25 and hover.enough(hover.elapsed(8.0))
    hover.stop()
    assert hover.elapsed(9.0) is None and hover.banked == 4.25


def test_start_again_restarts_the_clock() -> None:
    ramp = Dwell(1.0)
    ramp.start(18.0)
    assert ramp.enough(ramp.elapsed(19.0))
    ramp.start(20.5)  # e.g. the descent ramp after a PX4 link loss
    assert ramp.elapsed(21.0) == 0.5 and not ramp.enough(ramp.elapsed(21.0))
