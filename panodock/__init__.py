"""PanoDock: safe PX4 landings around people, seen by an upward-looking panoramic camera on the pad."""

from __future__ import annotations

__version__ = "0.1.0"
