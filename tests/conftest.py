from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def udp_port() -> int:
    return free_udp_port()


@pytest.fixture
def key_file(tmp_path: Path) -> Path:
    path = tmp_path / "pad.key"
    path.write_text(bytes(range(32)).hex() + "\n")
    os.chmod(path, 0o600)
    return path
