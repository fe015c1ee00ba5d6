"""The PanoDock dialect bindings (generated from ``mavlink_dialect/panodock.xml``).

Importing this package makes pymavlink speak MAVLink 2 with the PanoDock dialect (a superset of
common.xml): ``mavutil.mavlink_connection`` then decodes PANODOCK_* messages too. Use
:data:`mavlink` for the message classes and constants.
"""

from __future__ import annotations

import os
import sys

os.environ["MAVLINK20"] = "1"  # before pymavlink.mavutil is first imported

from pymavlink.dialects import v20  # noqa: E402  (a small package; does not load mavutil)

from panodock.dialect import panodock as mavlink  # noqa: E402

DIALECT_NAME = "panodock"
sys.modules.setdefault(f"pymavlink.dialects.v20.{DIALECT_NAME}", mavlink)
setattr(v20, DIALECT_NAME, mavlink)
# mavutil loads the dialect named here when it is first imported (its default, 'all', costs tens
# of MB and is not what we speak); ours is already registered, so nothing is generated.
if "pymavlink.mavutil" not in sys.modules:
    os.environ["MAVLINK_DIALECT"] = DIALECT_NAME
    # mavutil also imports the MAVLink 1 'all' dialect, only as a hint for bundlers, and carries on
    # without it when it cannot be imported; a None entry makes that import fail (about 4 MB less resident).
    sys.modules.setdefault("pymavlink.dialects.v10.all", None)  # type: ignore[arg-type]
from pymavlink import mavutil  # noqa: E402

mavutil.set_dialect(DIALECT_NAME)

MSG_ID_PERSONS = mavlink.MAVLINK_MSG_ID_PANODOCK_PERSONS
MSG_ID_PAD_STATUS = mavlink.MAVLINK_MSG_ID_PANODOCK_PAD_STATUS
MSG_ID_LANDING_STATE = mavlink.MAVLINK_MSG_ID_PANODOCK_LANDING_STATE
PERSONS_PER_PART = 10
MAX_PARTS = 15

__all__ = ["mavlink", "mavutil", "MSG_ID_PERSONS", "MSG_ID_PAD_STATUS", "MSG_ID_LANDING_STATE",
           "PERSONS_PER_PART", "MAX_PARTS"]
