"""The ground unit's parameters (prefix ``PDG_``): the one table every other form derives from."""

from __future__ import annotations

from dataclasses import replace

from panodock.params import ParamSpec as P
from panodock.params import ParamTable

GROUND_COMPONENT_ID = 100  # MAV_COMP_ID_CAMERA

RESTART_PARAMS = frozenset({"PDG_SYSID", "PDG_SIGNING", "PDG_INPUT_SIZE", "PDG_VEH_SYSID"})
"""Read once at start (links, signing, the detector's input); every other PDG_* applies at once."""

_GROUND_SPECS = [
    P("PDG_PAD_ID", "int32", 1, 1, 255, "", "Id of this pad, sent in every message."),
    P("PDG_SYSID", "int32", 200, 1, 255, "", "MAVLink system id of the pad unit."),
    P("PDG_CONF_THR", "float", 0.4, 0.01, 0.99, "", "Detector confidence threshold."),
    P("PDG_IOU_THR", "float", 0.45, 0.1, 0.95, "", "Non-maximum suppression IoU threshold."),
    P("PDG_INPUT_SIZE", "int32", 640, 160, 1920, "px", "Detector input size (square, multiple of 32)."),
    P("PDG_CAM_YAW", "float", 0.0, -180.0, 180.0, "deg",
      "Camera yaw offset: rotation from camera axes to the pad frame (north/east)."),
    P("PDG_FISH_CX", "float", -1.0, -1.0, 10000.0, "px", "Fisheye circle centre x (-1 = image centre)."),
    P("PDG_FISH_CY", "float", -1.0, -1.0, 10000.0, "px", "Fisheye circle centre y (-1 = image centre)."),
    P("PDG_FISH_R", "float", -1.0, -1.0, 10000.0, "px", "Fisheye circle radius (-1 = half the shorter side)."),
    P("PDG_PUB_RATE", "float", 30.0, 1.0, 60.0, "Hz", "Highest rate of persons messages."),
    P("PDG_LINK_BUDGET", "float", 2880.0, 100.0, 100000.0, "B/s",
      "Bytes per second the pad may use on its link; the sender lowers its rate to fit."),
    P("PDG_TRACK_HOLD", "float", 1.0, 0.0, 10.0, "s",
      "A track is kept this long after its last detection (a missed person is still there)."),
    P("PDG_STALL_TMO", "float", 0.5, 0.05, 10.0, "s", "No camera frame for this long = camera stalled (unhealthy)."),
    P("PDG_MIN_RATE", "float", 5.0, 0.5, 60.0, "Hz", "Processed frame rate below this = detector slow (degraded)."),
    P("PDG_MAX_LAT", "float", 0.5, 0.02, 10.0, "s",
      "Capture-to-send latency above this = detector slow (degraded)."),
    P("PDG_FISH_FOV", "float", 220.0, 90.0, 360.0, "deg",
      "Fisheye field of view imaged on the circle's edge (used when no calibration file is given)."),
    P("PDG_CAM_HEIGHT", "float", 0.12, 0.0, 3.0, "m",
      "Optical centre above the ground (height-prior distance estimate, used if the model is missing)."),
    P("PDG_TRACK_GATE", "float", 1.5, 0.1, 10.0, "m",
      "A detection farther than this from a track's predicted position starts a new track."),
    P("PDG_RANGE", "float", 6.0, 1.0, 12.7, "m", "Distance up to which the pad vouches to see people."),
    P("PDG_SIGNING", "int32", 1, 0, 1, "", "Sign the pad link (MAVLink 2 signing).",
      values=((0, "unsigned (testing only)"), (1, "signed"))),
    P("PDG_FIX_EN", "int32", 1, 0, 1, "", "Look for the drone's beacon and send PANODOCK_DRONE_FIX.",
      values=((0, "off"), (1, "on"))),
    P("PDG_FIX_RATE", "float", 30.0, 1.0, 60.0, "Hz", "Highest rate of drone fix messages."),
    P("PDG_FIX_DRIFT", "float", 3.0, 0.5, 20.0, "m",
      "How far the vehicle's own position may be off: the beacon is searched this far around it."),
    P("PDG_BCN_RADIUS", "float", 0.05, 0.005, 0.5, "m", "Radius of the drone's beacon disc (its apparent-size check)."),
    P("PDG_BCN_LANDED", "float", 0.05, 0.0, 1.0, "m",
      "Height of the beacon above the camera's optical centre when the vehicle stands on the pad."),
    P("PDG_VEH_SYSID", "int32", 1, 1, 255, "",
      "MAVLink system id of the vehicle (its MAV_SYS_ID): on the GCS link (--gcs) the pad answers as a "
      "component of this system, so a ground station lists the pad's parameters with the vehicle's."),
]

GROUND_PARAMS = ParamTable("ground", "PDG_", [replace(s, reboot_required=s.name in RESTART_PARAMS)
                                              for s in _GROUND_SPECS])
