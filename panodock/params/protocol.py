"""The MAVLink parameter protocol for one component, as PX4 serves it (pure: messages in, out).

Addressing: a request counts as ours when its target_system is our system id (never 0 or another
system) and its target_component is our compid or MAV_COMP_ID_ALL (0), as QGC sends.

PARAM_REQUEST_LIST → every PARAM_VALUE with index and count; PARAM_REQUEST_READ by name (param_index
-1) or by index → one PARAM_VALUE; PARAM_SET → type check (its param_type must be the parameter's:
MAV_PARAM_TYPE_INT32 or MAV_PARAM_TYPE_REAL32), range check and the rules between parameters, then
PARAM_VALUE with the new value. A refused set is answered at once with PARAM_VALUE carrying the
current (unchanged) value, which is how PX4 tells a client "refused", followed by PARAM_ERROR (common.xml,
id 345) with the reason code and a STATUSTEXT of at most 50 characters saying why; the whole reason
goes to ``on_refused`` (the unit's log). int32 values travel bytewise in the float field.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from panodock.dialect import mavlink
from panodock.params.spec import ParamError
from panodock.params.store import ParamStore
from panodock.params.wire import (
    MAV_PARAM_TYPE_INT32,
    MAV_PARAM_TYPE_REAL32,
    decode_param_id,
    decode_value,
    encode_value,
)

STATUSTEXT_LEN = 50
_TYPE_NAMES = {MAV_PARAM_TYPE_INT32: "INT32", MAV_PARAM_TYPE_REAL32: "REAL32"}
# PARAM_ERROR is work in progress in common.xml; sent when the generated dialect has it.
_HAS_PARAM_ERROR = hasattr(mavlink, "MAVLink_param_error_message")


class ParamProtocol:
    def __init__(self, store: ParamStore, *, system_id: int, component_id: int,
                 on_refused: Callable[[str, str], None] | None = None) -> None:
        self.store = store
        self.system_id = system_id
        self.component_id = component_id
        self.refused = 0
        self.on_refused = on_refused  # (parameter name, the whole reason)

    def _addressed_to_us(self, msg) -> bool:
        return msg.target_system == self.system_id and msg.target_component in (0, self.component_id)

    def value_message(self, name: str, index: int | None = None):
        table = self.store.table
        spec = table[name]
        wire = encode_value(self.store.get(name), spec.mav_type)
        return mavlink.MAVLink_param_value_message(spec.name.encode("ascii"), wire, spec.mav_type, len(table),
                                                   table.index(name) if index is None else index)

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
            if msg.target_component == 0:
                return []  # another component of the system may have it
            return self._error_replies(msg, name, f"{name}: unknown parameter", f"unknown parameter {name}",
                                       _param_error("DOES_NOT_EXIST"), with_value=False)
        spec = self.store.table[name]
        if msg.param_type != spec.mav_type:
            got = _TYPE_NAMES.get(msg.param_type, f"type {msg.param_type}")
            full = (f"{name}: PARAM_SET with {got} refused: the parameter is {_TYPE_NAMES[spec.mav_type]} "
                    f"({spec.type})")
            return self._error_replies(msg, name, full, f"{name}: is {_TYPE_NAMES[spec.mav_type]}, not {got}",
                                       _param_error("VALUE_OUT_OF_RANGE"))
        try:
            if spec.type == "int32":
                value: float | int = decode_value(msg.param_value, MAV_PARAM_TYPE_INT32)
            else:
                value = float(msg.param_value)
                if not math.isfinite(value):
                    raise ParamError(f"{name}: {value} is not a finite number; allowed {spec.range_text()}",
                                     f"{name}: not a finite number")
            self.store.set(name, value)
        except ParamError as exc:
            return self._error_replies(msg, name, str(exc), exc.short, _param_error("VALUE_OUT_OF_RANGE"))
        return [self.value_message(name)]

    def _error_replies(self, msg, name: str, full: str, short: str, code: int, *, with_value: bool = True) -> list:
        self.refused += 1
        if self.on_refused is not None:
            self.on_refused(name, full)
        replies = [self.value_message(name)] if with_value else []
        if _HAS_PARAM_ERROR:
            index = self.store.table.index(name) if name in self.store.table else -1
            src = (msg.get_srcSystem(), msg.get_srcComponent()) if hasattr(msg, "get_srcSystem") else (0, 0)
            replies.append(mavlink.MAVLink_param_error_message(src[0] or 0, src[1] or 0,
                                                               name.encode("ascii", "replace")[:16], index, code))
        replies.append(statustext(short))
        return replies


def _param_error(kind: str) -> int:
    return int(getattr(mavlink, f"MAV_PARAM_ERROR_{kind}", 0))


def statustext(text: str):
    """A warning STATUSTEXT of at most 50 characters (the field's length: longer is cut by clients)."""
    if len(text) > STATUSTEXT_LEN:
        text = text[:STATUSTEXT_LEN - 1] + "~"
    return mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_WARNING, text.encode("ascii", "replace"))
