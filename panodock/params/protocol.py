"""The MAVLink parameter protocol for one component, as PX4 serves it (pure: messages in, out).

PARAM_REQUEST_LIST (to our compid or MAV_COMP_ID_ALL) → every PARAM_VALUE with index and count;
PARAM_REQUEST_READ by name (param_index -1) or by index → one PARAM_VALUE; PARAM_SET → range check,
then PARAM_VALUE with the new value, or with the old value plus a STATUSTEXT saying why it was
refused. int32 values travel bytewise in the float field.
"""

from __future__ import annotations

import math

from panodock.dialect import mavlink
from panodock.params.spec import ParamError
from panodock.params.store import ParamStore
from panodock.params.wire import MAV_PARAM_TYPE_INT32, decode_param_id, decode_value, encode_value


class ParamProtocol:
    def __init__(self, store: ParamStore, *, system_id: int, component_id: int) -> None:
        self.store = store
        self.system_id = system_id
        self.component_id = component_id
        self.refused = 0

    def _addressed_to_us(self, msg) -> bool:
        return (msg.target_system in (0, self.system_id)
                and msg.target_component in (0, self.component_id))

    def value_message(self, name: str):
        table = self.store.table
        spec = table[name]
        wire = encode_value(self.store.get(name), spec.mav_type)
        return mavlink.MAVLink_param_value_message(spec.name.encode("ascii"), wire, spec.mav_type, len(table),
                                                   table.index(name))

    def handle(self, msg) -> list:
        """The messages to send in answer to ``msg`` (empty when it is not for us)."""
        kind = msg.get_type()
        if kind not in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            return []
        if not self._addressed_to_us(msg):
            return []
        if kind == "PARAM_REQUEST_LIST":
            return [self.value_message(spec.name) for spec in self.store.table]
        if kind == "PARAM_REQUEST_READ":
            try:
                if msg.param_index >= 0:
                    name = self.store.table.at(msg.param_index).name
                else:
                    name = self.store.table[decode_param_id(msg.param_id)].name
            except ParamError:
                return []  # PX4 stays silent for an unknown parameter
            return [self.value_message(name)]
        return self._handle_set(msg)

    def _handle_set(self, msg) -> list:
        name = decode_param_id(msg.param_id)
        if name not in self.store.table:
            return [] if msg.target_component == 0 else [self._statustext(f"unknown parameter {name}")]
        spec = self.store.table[name]
        try:
            if msg.param_type == MAV_PARAM_TYPE_INT32:
                value: float | int = decode_value(msg.param_value, MAV_PARAM_TYPE_INT32)
            else:
                value = float(msg.param_value)
                if spec.type == "int32" and math.isfinite(value) and not value.is_integer():
                    raise ParamError(f"{name}: {value} is not an integer; allowed {spec.range_text()}")
            self.store.set(name, value)
        except ParamError as exc:
            self.refused += 1
            return [self._statustext(str(exc)), self.value_message(name)]
        return [self.value_message(name)]

    def _statustext(self, text: str):
        return mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_WARNING,
                                                  text[:50].encode("ascii", "replace"))
