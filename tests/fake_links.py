"""A link stand-in for tests: keeps what is sent; nothing arrives unless a test hands it over."""

from __future__ import annotations


class RecordingLink:
    signing = None

    def __init__(self) -> None:
        self.sent: list = []

    def send(self, msg) -> None:
        self.sent.append(msg)

    def poll(self) -> list:
        return []
