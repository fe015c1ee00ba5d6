from __future__ import annotations

import os
from pathlib import Path

import pytest

from panodock.harness.sim.closed_loop import free_udp_port


@pytest.fixture
def udp_port() -> int:
    return free_udp_port()


@pytest.fixture
def key_file(tmp_path: Path) -> Path:
    path = tmp_path / "pad.key"
    path.write_text(bytes(range(32)).hex() + "\n")
    os.chmod(path, 0o600)
    return path


@pytest.fixture
def broker(tmp_path: Path):
    """A real Mosquitto broker of its own on a free port (see tests/test_mqtt.py's Broker)."""
    from tests.test_mqtt import Broker

    b = Broker(tmp_path)
    b.start()
    yield b
    b.stop()
