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
    <enum name="PANODOCK_LANDING_CAUSE">
      <description>Cause of the air unit's latest decision (PANODOCK_LANDING_STATE.cause): the cause of its last state transition, or of a later decision inside the state that this enum names. The description is the text an operator reads.</description>
      <entry value="0" name="PANODOCK_LANDING_CAUSE_UNKNOWN"><description>No cause known: none given yet, one this dialect does not name, or an air unit that does not send the field.</description></entry>
      <entry value="1" name="PANODOCK_LANDING_CAUSE_PERSON_IN_ZONE"><description>A person in the scan zone around the pad: retreating to hover.</description></entry>
      <entry value="2" name="PANODOCK_LANDING_CAUSE_LANDING_ABORTED"><description>A person came into the zone during the descent onto the pad: landing aborted, climbing back to retreat.</description></entry>
      <entry value="3" name="PANODOCK_LANDING_CAUSE_HOVER_TIMEOUT"><description>Someone still in the zone after the hover timeout: emergency landing on a spot away from people.</description></entry>
      <entry value="4" name="PANODOCK_LANDING_CAUSE_BATTERY_LOW"><description>Battery low: going to the pre-landing point at once, or landing away from people without waiting.</description></entry>
      <entry value="5" name="PANODOCK_LANDING_CAUSE_PERSON_IN_ZONE_BATTERY_LOW"><description>A person in the scan zone with the battery low: emergency landing without hovering.</description></entry>
      <entry value="6" name="PANODOCK_LANDING_CAUSE_SPOT_CHOSEN"><description>A landing spot away from everyone was chosen: flying there.</description></entry>
      <entry value="7" name="PANODOCK_LANDING_CAUSE_SPOT_INFEASIBLE"><description>No landing spot far enough from everyone: hovering at the safe height, searching again.</description></entry>
      <entry value="8" name="PANODOCK_LANDING_CAUSE_SPOT_REACHED"><description>Above the chosen landing spot at the safe height: descending there, people watched.</description></entry>
      <entry value="9" name="PANODOCK_LANDING_CAUSE_SPOT_UNSAFE"><description>A person came too near the landing spot: climbing to the safe height and choosing another.</description></entry>
      <entry value="10" name="PANODOCK_LANDING_CAUSE_SPOT_APPROACHED"><description>A person heading for the landing spot would reach it before touchdown: climbing to the safe height and choosing another.</description></entry>
      <entry value="11" name="PANODOCK_LANDING_CAUSE_REPLANS_EXHAUSTED"><description>Too many re-plans in this approach: holding at the safe height until the zone clears.</description></entry>
      <entry value="12" name="PANODOCK_LANDING_CAUSE_FEED_UNKNOWN"><description>The pad's persons feed is unknown (stale, unsigned or unhealthy): holding, not descending.</description></entry>
      <entry value="13" name="PANODOCK_LANDING_CAUSE_FEED_KNOWN"><description>The pad's persons feed is known again: resuming.</description></entry>
      <entry value="14" name="PANODOCK_LANDING_CAUSE_BATTERY_LOW_FEED_UNKNOWN"><description>Battery low with the persons feed unknown: landing on the pad with PX4's land mode, or holding until PX4's battery failsafe acts.</description></entry>
      <entry value="15" name="PANODOCK_LANDING_CAUSE_ZONE_CLEAR"><description>The zone stayed clear: landing on the pad, or resuming the approach.</description></entry>
      <entry value="16" name="PANODOCK_LANDING_CAUSE_RETREAT_REACHED"><description>At the retreat point: hovering until the zone is clear or the hover timeout.</description></entry>
      <entry value="17" name="PANODOCK_LANDING_CAUSE_TOUCHDOWN"><description>Touchdown: PX4 reports the vehicle on the ground; disarming.</description></entry>
      <entry value="18" name="PANODOCK_LANDING_CAUSE_MOTOR_STOP"><description>In ground contact with a person near: stopping the motors (forced disarm).</description></entry>
      <entry value="19" name="PANODOCK_LANDING_CAUSE_LANDED"><description>Disarmed on the ground: landed.</description></entry>
      <entry value="20" name="PANODOCK_LANDING_CAUSE_DISARMED_IN_FLIGHT"><description>Disarmed without a landing: the air unit stopped.</description></entry>
      <entry value="21" name="PANODOCK_LANDING_CAUSE_TAKEOFF_WAIT"><description>Not arming: someone in or heading into the take-off zone, or the persons feed unknown; waiting on the ground.</description></entry>
      <entry value="22" name="PANODOCK_LANDING_CAUSE_TAKEOFF_ZONE_CLEAR"><description>Take-off zone clear: waiting the clear time before arming.</description></entry>
      <entry value="23" name="PANODOCK_LANDING_CAUSE_TAKEOFF_REFUSED"><description>Take-off refused: the take-off zone did not clear within the wait; not flying.</description></entry>
      <entry value="24" name="PANODOCK_LANDING_CAUSE_TAKEOFF_BATTERY_LOW"><description>Battery low on the ground: not taking off.</description></entry>
      <entry value="25" name="PANODOCK_LANDING_CAUSE_TAKEOFF_ABORTED"><description>Someone came into the take-off zone (or the battery ran low) before lift-off: take-off aborted, disarming.</description></entry>
      <entry value="26" name="PANODOCK_LANDING_CAUSE_TAKEOFF_ABORT_FAILED"><description>The vehicle lifted off before the take-off abort disarmed it: climbing on, out of reach.</description></entry>
      <entry value="27" name="PANODOCK_LANDING_CAUSE_ARMED"><description>Armed in OFFBOARD: taking off.</description></entry>
      <entry value="28" name="PANODOCK_LANDING_CAUSE_TAKEOFF_DONE"><description>Take-off height reached: flying the mission, or to the pre-landing point without waypoints.</description></entry>
      <entry value="29" name="PANODOCK_LANDING_CAUSE_MISSION_DONE"><description>Last waypoint reached: flying to the pre-landing point.</description></entry>
      <entry value="30" name="PANODOCK_LANDING_CAUSE_PILOT_TAKEOVER"><description>The vehicle left OFFBOARD while armed: the pilot or PX4 has control; the air unit commands nothing.</description></entry>
      <entry value="31" name="PANODOCK_LANDING_CAUSE_OTHER_IN_CONTROL"><description>Someone else has control (the vehicle was not in OFFBOARD when the air unit would take it): the air unit commands nothing.</description></entry>
      <entry value="32" name="PANODOCK_LANDING_CAUSE_OFFBOARD_REFUSED"><description>PX4 refused OFFBOARD every time it was asked: not flying, or PX4 keeps holding.</description></entry>
      <entry value="33" name="PANODOCK_LANDING_CAUSE_ARM_REFUSED"><description>PX4 refused to arm every time it was asked: not flying.</description></entry>
      <entry value="34" name="PANODOCK_LANDING_CAUSE_LAND_REFUSED"><description>PX4 did not accept its land mode: holding; PX4's own failsafes act.</description></entry>
      <entry value="35" name="PANODOCK_LANDING_CAUSE_TAKEBACK"><description>The air unit started with the vehicle airborne: taking the flight back at the safe height, then landing as usual.</description></entry>
      <entry value="36" name="PANODOCK_LANDING_CAUSE_AIRBORNE_START_HOLD"><description>The air unit started with the vehicle airborne in OFFBOARD and no pad position: holding where it is.</description></entry>
      <entry value="37" name="PANODOCK_LANDING_CAUSE_PX4_LINK_LOST"><description>PX4 link lost (no fresh heartbeat or position): holding the last setpoint's position, no decisions.</description></entry>
      <entry value="38" name="PANODOCK_LANDING_CAUSE_PX4_LINK_BACK"><description>PX4 link back: deciding again.</description></entry>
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
      <description>The air unit's landing state, sent to the pad at 2 Hz and on every change of state or cause.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Time on the air unit's clock (milliseconds since it started).</field>
      <field type="float" name="spot_north" units="m">Chosen landing spot, pad-frame north (NaN when none chosen).</field>
      <field type="float" name="spot_east" units="m">Chosen landing spot, pad-frame east (NaN when none chosen).</field>
      <field type="float" name="vehicle_north" units="m">Vehicle position relative to the pad, north.</field>
      <field type="float" name="vehicle_east" units="m">Vehicle position relative to the pad, east.</field>
      <field type="float" name="vehicle_down" units="m">Vehicle position relative to the pad, down (negative above the pad).</field>
      <field type="uint16_t" name="nearest_person_dm" units="dm">Distance from the landing target to the nearest person (65535 = none or unknown).</field>
      <field type="uint8_t" name="pad_id">Id of the pad the vehicle lands on.</field>
      <field type="uint8_t" name="state" enum="PANODOCK_MISSION_STATE">Mission state.</field>
      <extensions/>
      <field type="uint8_t" name="cause" enum="PANODOCK_LANDING_CAUSE">Cause of the latest decision: the last state transition's, or a later one inside the state that the enum names (0 = unknown; 0 too from an air unit that predates the field).</field>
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
