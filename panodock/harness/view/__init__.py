"""``panodock view``: the operator page for a fleet on an MQTT broker, or for a recorded flight."""
