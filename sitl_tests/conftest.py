"""Closed-loop tests over real sockets.

By default the air unit flies the simulated PX4 in lockstep (simulated time). Set
``PANODOCK_FCU_URL`` (e.g. ``udpin:0.0.0.0:14540`` for PX4 SITL instance 0) to fly another MAVLink
vehicle instead: the tests then run unchanged in real time, and those that need simulator hooks
(the pilot's RC switch, the battery) are skipped with the reason.
"""

from __future__ import annotations

import os

import pytest

FCU_URL = os.environ.get("PANODOCK_FCU_URL") or None


@pytest.fixture
def fcu_url() -> str | None:
    return FCU_URL
