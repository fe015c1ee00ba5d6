"""The PanoDock MAVLink dialect (``panodock.xml``) and the tool that generates its bindings."""

from __future__ import annotations

from pathlib import Path

XML_PATH = Path(__file__).with_name("panodock.xml")
