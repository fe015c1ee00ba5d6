"""The fisheye calibration in use, as one value: the camera model and its CRC-32.

The pipeline's stages localize with :attr:`Calibration.camera` and the pad status reports
:attr:`Calibration.crc` (with the circle and the yaw), so that the drone and a ground station can
tell which calibration the positions were computed with. The CRC is computed here only, from the
camera model itself, so a change of the model (a ``PDG_FISH_*`` or ``PDG_CAM_YAW`` change, another
calibration file) always changes what the status reports with it.
"""

from __future__ import annotations

import json
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from panodock.fisheye import FisheyeCamera


@dataclass(frozen=True)
class Calibration:
    """A camera model and the CRC-32 of its canonical JSON (``FisheyeCamera.to_dict``, keys sorted)."""

    camera: FisheyeCamera
    crc: int = field(init=False)

    def __post_init__(self) -> None:
        text = json.dumps(self.camera.to_dict(), sort_keys=True)
        object.__setattr__(self, "crc", zlib.crc32(text.encode()) & 0xFFFFFFFF)


def read_calibration(path: Path) -> FisheyeCamera:
    """A calibration file: ``FisheyeCamera.to_dict()`` JSON, or a recording's JSON with ``camera``."""
    try:
        data = json.loads(Path(path).read_text())
        return FisheyeCamera.from_dict(data.get("camera", data) if isinstance(data, dict) else {})
    except (OSError, json.JSONDecodeError, ValueError, AttributeError) as exc:
        raise ValueError(f"{path}: not a usable fisheye calibration: {exc}") from None
