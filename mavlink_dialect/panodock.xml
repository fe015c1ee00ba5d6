<?xml version="1.0"?>
<!--
  PanoDock MAVLink dialect: what the landing pad (ground unit) tells the drone's companion (air unit)
  about the people around the pad, and what the air unit tells the pad back.

  Frames: "pad frame" = north/east metres from the pad camera, already rotated by the camera's yaw
  offset (north-aligned like PX4's LOCAL_POSITION_NED). The air unit adds the pad's position in its
  own local NED frame.

  Sizing: a 57,600-baud SiK radio carries at most 5,760 B/s. PANODOCK_PERSONS carries 10 persons in
  51 payload bytes (76 bytes on the wire, signed), so 10 persons at 30 Hz use 2,280 B/s (40 %).
  PANODOCK_DRONE_FIX carries the drone's position seen by the pad camera in 33 payload bytes (58 on
  the wire, signed): 1,740 B/s at 30 Hz; the sender gives the persons messages priority within its
  budget. Message ids 50000-50003 lie in a range that no public dialect uses.
-->
<mavlink>
  <include>common.xml</include>
  <version>1</version>
  <dialect>0</dialect>
  <enums>
    <enum name="PANODOCK_PAD_HEALTH">
      <description>Overall health of the pad's perception. Anything but HEALTHY means the vehicle must treat the persons feed as unknown.</description>
      <entry value="0" name="PANODOCK_PAD_HEALTH_UNKNOWN"><description>Health not determined (starting up).</description></entry>
      <entry value="1" name="PANODOCK_PAD_HEALTH_HEALTHY"><description>Camera, detector and distance estimator work within their limits.</description></entry>
      <entry value="2" name="PANODOCK_PAD_HEALTH_DEGRADED"><description>Working but outside a limit (see faults); persons are still reported but must not be trusted as "clear".</description></entry>
      <entry value="3" name="PANODOCK_PAD_HEALTH_UNHEALTHY"><description>Not able to see people (camera stalled, model missing, ...).</description></entry>
    </enum>
    <enum name="PANODOCK_PAD_FAULT" bitmask="true">
      <description>Faults of the pad, a bit each.</description>
      <entry value="1" name="PANODOCK_PAD_FAULT_CAMERA_STALLED"><description>No new camera frame within the stall timeout.</description></entry>
      <entry value="2" name="PANODOCK_PAD_FAULT_DETECTOR_SLOW"><description>Processed frame rate below its minimum or latency above its maximum.</description></entry>
      <entry value="4" name="PANODOCK_PAD_FAULT_MODEL_MISSING"><description>Detector or distance model could not be loaded.</description></entry>
      <entry value="8" name="PANODOCK_PAD_FAULT_CALIBRATION_MISSING"><description>Fisheye calibration missing or invalid; defaults in use.</description></entry>
      <entry value="16" name="PANODOCK_PAD_FAULT_LINK_SATURATED"><description>The sender lowered its persons rate to fit the link budget.</description></entry>
      <entry value="32" name="PANODOCK_PAD_FAULT_SIMULATED"><description>The persons come from a simulator, not a camera.</description></entry>
    </enum>
    <enum name="PANODOCK_MISSION_STATE">
      <description>State of the air unit's mission state machine.</description>
      <entry value="0" name="PANODOCK_MISSION_STATE_INIT"><description>Connecting, streaming setpoints, asking for OFFBOARD and arming.</description></entry>
      <entry value="1" name="PANODOCK_MISSION_STATE_TAKEOFF"><description>Climbing to the take-off height.</description></entry>
      <entry value="2" name="PANODOCK_MISSION_STATE_MISSION"><description>Flying the mission waypoints.</description></entry>
      <entry value="3" name="PANODOCK_MISSION_STATE_PRELANDING"><description>Going to / waiting at the pre-landing point above the pad.</description></entry>
      <entry value="4" name="PANODOCK_MISSION_STATE_RETREAT"><description>Someone is in the scan zone: flying to the retreat point.</description></entry>
      <entry value="5" name="PANODOCK_MISSION_STATE_HOVER"><description>Hovering at the retreat point until the zone is clear or the hover timeout.</description></entry>
      <entry value="6" name="PANODOCK_MISSION_STATE_EMERGENCY_LANDING"><description>Flying to the landing spot chosen away from people.</description></entry>
      <entry value="7" name="PANODOCK_MISSION_STATE_LANDING"><description>Descending, people watched to touchdown.</description></entry>
      <entry value="8" name="PANODOCK_MISSION_STATE_LANDED"><description>On the ground and disarmed.</description></entry>
      <entry value="9" name="PANODOCK_MISSION_STATE_HOLD"><description>Holding: the persons feed is unknown, no descent.</description></entry>
      <entry value="10" name="PANODOCK_MISSION_STATE_PILOT"><description>A pilot took the vehicle out of OFFBOARD: the air unit commands nothing.</description></entry>
      <entry value="11" name="PANODOCK_MISSION_STATE_ABORTED"><description>The air unit gave up (e.g. OFFBOARD refused) and commands nothing.</description></entry>
    </enum>
    <enum name="PANODOCK_DRONE_FIX_FLAGS" bitmask="true">
      <description>How a PANODOCK_DRONE_FIX was made, a bit each.</description>
      <entry value="1" name="PANODOCK_DRONE_FIX_FLAGS_RANGE_FROM_HEIGHT"><description>Range from the vehicle's height above the pad (its PANODOCK_LANDING_STATE); otherwise from the beacon's apparent size (coarse).</description></entry>
      <entry value="2" name="PANODOCK_DRONE_FIX_FLAGS_SIZE_MISMATCH"><description>The beacon's apparent size disagrees with the range by more than the size check allows.</description></entry>
      <entry value="4" name="PANODOCK_DRONE_FIX_FLAGS_NEAR_HORIZON"><description>Seen within 20 degrees of the horizon: the range is sensitive to the height.</description></entry>
      <entry value="8" name="PANODOCK_DRONE_FIX_FLAGS_CLIPPED"><description>The beacon touches the search region's or the circle's edge: the centre may be biased.</description></entry>
      <entry value="16" name="PANODOCK_DRONE_FIX_FLAGS_SEARCH_PREDICTED"><description>Found in the region around the predicted position (not a whole-circle search).</description></entry>
      <entry value="32" name="PANODOCK_DRONE_FIX_FLAGS_SIMULATED"><description>The frame comes from a simulator, not a camera.</description></entry>
    </enum>
  </enums>
  <messages>
    <message id="50000" name="PANODOCK_PERSONS">
      <description>The persons seen in one processed camera frame of the pad, in the pad frame. Sent for EVERY processed frame, also when nobody is seen (count = 0): silence is not "clear". A frame with more than 10 persons is split into parts that share time_boot_ms and frame_seq; the receiver uses a frame only once all its parts have arrived. Person k of a part is the k-th entry of each array; entries past the part's persons are 0. A person's distance to the camera is the norm of (north, east). Positions saturate at +-12.7 m keeping the bearing (scale so the larger component is 127 dm).</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Capture time of the frame on the pad's clock (milliseconds since the pad unit started).</field>
      <field type="uint16_t" name="frame_seq">Sequence number of the processed frame (wraps at 65535).</field>
      <field type="uint16_t" name="latency_ms" units="ms">Time from frame capture to this message's sending, on the pad; the receiver adds its own receive age to judge staleness without clock sync.</field>
      <field type="uint8_t" name="pad_id">Id of the pad that saw the persons.</field>
      <field type="uint8_t" name="count">Number of persons in the whole frame (all parts).</field>
      <field type="uint8_t" name="parts">Part index in the high 4 bits (0-based) and the number of parts in the low 4 bits (1-15).</field>
      <field type="int8_t[10]" name="north_dm" units="dm">Pad-frame north position of each person of this part.</field>
      <field type="int8_t[10]" name="east_dm" units="dm">Pad-frame east position of each person of this part.</field>
      <field type="uint8_t[10]" name="confidence" units="%">Detection confidence of each person of this part (0-100).</field>
      <field type="uint8_t[10]" name="track_id">Track id of each person (1-255, wraps; 0 = not tracked). Stays the same for the same person across frames.</field>
    </message>
    <message id="50001" name="PANODOCK_PAD_STATUS">
      <description>Health and calibration of the pad, sent at 1 Hz and on every change of health.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Time on the pad's clock (milliseconds since the pad unit started).</field>
      <field type="uint32_t" name="calibration_crc">CRC-32 of the fisheye calibration in use (0 = defaults).</field>
      <field type="int32_t" name="lat" units="degE7">Pad latitude (WGS84), INT32_MAX if unknown.</field>
      <field type="int32_t" name="lon" units="degE7">Pad longitude (WGS84), INT32_MAX if unknown.</field>
      <field type="uint16_t" name="faults" enum="PANODOCK_PAD_FAULT" display="bitmask">Faults present now.</field>
      <field type="uint16_t" name="detector_rate_chz" units="cHz">Processed frames per second over the last second, times 100.</field>
      <field type="uint16_t" name="latency_ms" units="ms">Median capture-to-send latency over the last second.</field>
      <field type="uint16_t" name="fisheye_cx" units="px">Fisheye circle centre x in the image.</field>
      <field type="uint16_t" name="fisheye_cy" units="px">Fisheye circle centre y in the image.</field>
      <field type="uint16_t" name="fisheye_radius" units="px">Fisheye circle radius.</field>
      <field type="int16_t" name="yaw_offset_cdeg" units="cdeg">Camera yaw offset used to rotate camera coordinates into the pad frame.</field>
      <field type="uint16_t" name="range_dm" units="dm">Distance up to which the pad vouches to see people.</field>
      <field type="uint8_t" name="pad_id">Id of the pad.</field>
      <field type="uint8_t" name="health" enum="PANODOCK_PAD_HEALTH">Overall health.</field>
      <field type="uint8_t" name="persons_rate_hz" units="Hz">Rate at which PANODOCK_PERSONS is sent now.</field>
    </message>
    <message id="50002" name="PANODOCK_LANDING_STATE">
      <description>The air unit's landing state, sent to the pad at 2 Hz and on every state change.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Time on the air unit's clock (milliseconds since it started).</field>
      <field type="float" name="spot_north" units="m">Chosen landing spot, pad-frame north (NaN when none chosen).</field>
      <field type="float" name="spot_east" units="m">Chosen landing spot, pad-frame east (NaN when none chosen).</field>
      <field type="float" name="vehicle_north" units="m">Vehicle position relative to the pad, north.</field>
      <field type="float" name="vehicle_east" units="m">Vehicle position relative to the pad, east.</field>
      <field type="float" name="vehicle_down" units="m">Vehicle position relative to the pad, down (negative above the pad).</field>
      <field type="uint16_t" name="nearest_person_dm" units="dm">Distance from the landing target to the nearest person (65535 = none or unknown).</field>
      <field type="uint8_t" name="pad_id">Id of the pad the vehicle lands on.</field>
      <field type="uint8_t" name="state" enum="PANODOCK_MISSION_STATE">Mission state.</field>
    </message>
    <message id="50003" name="PANODOCK_DRONE_FIX">
      <description>The drone (its beacon) seen by the pad camera in one processed frame, relative to the pad camera in the pad frame. Sent for a processed frame in which the drone was found, at most at the camera rate. The unit direction lets the receiver intersect the ray with its own height; the position is the ray intersected with the height the pad knows (flags). The covariance is given as three standard deviations and the three correlation coefficients of (north, east, down).</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Capture time of the frame on the pad's clock (milliseconds since the pad unit started), the clock TIMESYNC answers with.</field>
      <field type="int16_t" name="north_cm" units="cm">Beacon position relative to the pad camera, pad-frame north.</field>
      <field type="int16_t" name="east_cm" units="cm">Beacon position relative to the pad camera, pad-frame east.</field>
      <field type="int16_t" name="down_cm" units="cm">Beacon position relative to the pad camera, down (negative above the camera).</field>
      <field type="int16_t" name="dir_north" units="1e-4">Unit direction from the camera to the beacon, north component, times 10000.</field>
      <field type="int16_t" name="dir_east" units="1e-4">Unit direction, east component, times 10000.</field>
      <field type="int16_t" name="dir_down" units="1e-4">Unit direction, down component, times 10000 (negative: above the camera).</field>
      <field type="uint16_t" name="sd_north_mm" units="mm">Standard deviation of north (65535 = unknown).</field>
      <field type="uint16_t" name="sd_east_mm" units="mm">Standard deviation of east (65535 = unknown).</field>
      <field type="uint16_t" name="sd_down_mm" units="mm">Standard deviation of down (65535 = unknown).</field>
      <field type="uint16_t" name="latency_ms" units="ms">Time from frame capture to this message's sending, on the pad.</field>
      <field type="uint16_t" name="frame_seq">Sequence number of the processed frame (that of its PANODOCK_PERSONS).</field>
      <field type="int8_t" name="corr_ne" units="1e-2">Correlation coefficient of north and east, times 100.</field>
      <field type="int8_t" name="corr_nd" units="1e-2">Correlation coefficient of north and down, times 100.</field>
      <field type="int8_t" name="corr_ed" units="1e-2">Correlation coefficient of east and down, times 100.</field>
      <field type="uint8_t" name="pad_id">Id of the pad that saw the drone.</field>
      <field type="uint8_t" name="quality" units="%">How much the detection is trusted (0-100).</field>
      <field type="uint8_t" name="flags" enum="PANODOCK_DRONE_FIX_FLAGS" display="bitmask">How the fix was made.</field>
      <field type="uint8_t" name="size_ratio" units="%">Apparent beacon size over the size expected at this range, percent (0 = not measured, 255 = 255 % or more).</field>
    </message>
  </messages>
</mavlink>
