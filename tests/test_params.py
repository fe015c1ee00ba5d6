"""PX4-style parameters: table rules, values, atomic files, and the MAVLink protocol with a real GCS."""

from __future__ import annotations

import json
import math
import time

import pytest

from air.parameters import AIR_COMPONENT_ID, AIR_PARAMS
from ground.parameters import GROUND_PARAMS
from panodock.dialect import mavlink, mavutil
from panodock.link import MavLink
from panodock.params import ParamError, ParamSpec, ParamStore, ParamTable
from panodock.params.protocol import ParamProtocol
from panodock.params.server import ParamServer
from panodock.params.wire import MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32, decode_value, encode_value


def test_tables_follow_px4_rules():
    for table in (AIR_PARAMS, GROUND_PARAMS):
        assert len(table) > 10
        for spec in table:
            assert len(spec.name) <= 16 and spec.name.startswith(table.prefix)
            assert spec.description and spec.min <= spec.default <= spec.max


def test_spec_refuses_long_names_and_bad_defaults():
    with pytest.raises(ParamError, match="at most 16"):
        ParamSpec("PDA_THIS_NAME_IS_TOO_LONG", "float", 0, 0, 1, "", "x")
    with pytest.raises(ParamError, match="at most 16"):
        ParamSpec("pda_lower", "float", 0, 0, 1, "", "x")
    with pytest.raises(ParamError, match="outside"):
        ParamSpec("PDA_X", "float", 5, 0, 1, "", "x")
    with pytest.raises(ParamError, match="prefix"):
        ParamTable("air", "PDA_", [ParamSpec("PDG_X", "float", 0, 0, 1, "", "x")])


def test_values_are_validated_with_the_allowed_range():
    store = ParamStore(AIR_PARAMS)
    assert store.set("PDA_R_SCAN", "4.5", persist=False) == 4.5
    with pytest.raises(ParamError, match=r"PDA_R_SCAN: 99 outside the allowed range \[0.5, 12\] m"):
        store.set("PDA_R_SCAN", 99)
    with pytest.raises(ParamError, match="not a finite number"):
        store.set("PDA_R_SCAN", float("nan"))
    with pytest.raises(ParamError, match="not an integer"):
        store.set("PDA_OFFB_RETRY", 2.5)
    with pytest.raises(ParamError, match=r"outside the allowed range \[0, 1\]"):
        ParamStore(GROUND_PARAMS).set("PDG_SIGNING", 3)
    gappy = ParamTable("t", "T_", [ParamSpec("T_MODE", "int32", 0, 0, 4, "", "m", values=((0, "a"), (4, "b")))])
    with pytest.raises(ParamError, match=r"not one of 0 \(a\), 4 \(b\)"):
        ParamStore(gappy).set("T_MODE", 2)
    with pytest.raises(ParamError, match="unknown parameter"):
        store.set("PDA_NOPE", 1)
    assert store.get("PDA_R_SCAN") == 4.5  # refused sets changed nothing


def test_int32_travels_bytewise_like_px4():
    wire = encode_value(5, MAV_PARAM_TYPE_INT32)
    assert wire != 5.0 and decode_value(wire, MAV_PARAM_TYPE_INT32) == 5
    assert decode_value(encode_value(-7, MAV_PARAM_TYPE_INT32), MAV_PARAM_TYPE_INT32) == -7
    assert decode_value(encode_value(0.25, MAV_PARAM_TYPE_REAL32), MAV_PARAM_TYPE_REAL32) == 0.25


def test_file_is_written_atomically_and_survives_a_restart(tmp_path):
    path = tmp_path / "air.json"
    store, report = ParamStore.open(AIR_PARAMS, path)
    assert report.problems == ()
    store.set("PDA_ALPHA", 1.5)
    assert [p.name for p in tmp_path.iterdir()] == ["air.json"]  # no temp file left behind
    again, report = ParamStore.open(AIR_PARAMS, path)
    assert again.get("PDA_ALPHA") == 1.5 and report.loaded == 1  # only what a user set is saved
    assert json.loads(path.read_text())["params"] == {"PDA_ALPHA": 1.5}


def test_a_value_derived_at_run_time_is_never_saved(tmp_path):
    path = tmp_path / "ground.json"
    store, _ = ParamStore.open(GROUND_PARAMS, path)
    store.set("PDG_CAM_YAW", 37.5, persist=False)  # as the camera model does
    store.set("PDG_CONF_THR", 0.5)
    assert json.loads(path.read_text())["params"] == {"PDG_CONF_THR": 0.5}


def test_corrupt_file_is_reported_by_path_left_untouched_and_never_overwritten(tmp_path):
    path = tmp_path / "air.json"
    content = '{"format": "panodock-params/1", "unit": "air", "params": {"PDA_ALPHA": 1.'
    path.write_text(content)
    store, report = ParamStore.open(AIR_PARAMS, path)
    assert report.unreadable and str(path) in report.problems[0] and "left untouched" in report.problems[0]
    assert store.get("PDA_ALPHA") == 1.0
    with pytest.raises(ParamError, match="not overwritten"):
        store.set("PDA_ALPHA", 2.0)
    assert store.get("PDA_ALPHA") == 1.0
    assert [p.name for p in tmp_path.iterdir()] == ["air.json"] and path.read_text() == content


def test_a_file_that_cannot_be_written_changes_nothing(tmp_path):
    where = tmp_path / "dir.json"
    where.mkdir()
    store, report = ParamStore.open(AIR_PARAMS, where)
    assert report.unreadable
    with pytest.raises(ParamError):
        store.set("PDA_ALPHA", 2.0)
    assert where.is_dir() and list(where.iterdir()) == [] and store.get("PDA_ALPHA") == 1.0
    store, _ = ParamStore.open(AIR_PARAMS, "/proc/panodock-test.json")
    with pytest.raises(ParamError, match="cannot write"):
        store.set("PDA_ALPHA", 2.0)
    assert store.get("PDA_ALPHA") == 1.0


def test_rules_between_parameters_are_checked_at_set_time():
    store = ParamStore(AIR_PARAMS)
    with pytest.raises(ParamError, match="PDA_R_SEARCH 5 m exceeds PDA_R_SCAN 3 m") as refused:
        store.set("PDA_R_SEARCH", 5)
    assert len(refused.value.short) <= 50 and store.get("PDA_R_SEARCH") == 1.0
    store.set("PDA_R_SCAN", 6)
    assert store.set("PDA_R_SEARCH", 5) == 5.0
    with pytest.raises(ParamError, match="PDA_R_SEARCH 5 m exceeds PDA_R_SCAN 0.6 m"):
        store.set("PDA_R_SCAN", 0.6)


def test_out_of_range_value_in_file_keeps_default_and_is_reported(tmp_path):
    path = tmp_path / "air.json"
    path.write_text(json.dumps({"format": "panodock-params/1", "unit": "air",
                                "params": {"PDA_R_SCAN": 100.0, "PDA_ALPHA": 2.0}}))
    store, report = ParamStore.open(AIR_PARAMS, path)
    assert store.get("PDA_R_SCAN") == 3.0 and store.get("PDA_ALPHA") == 2.0
    assert len(report.problems) == 1 and "PDA_R_SCAN" in report.problems[0]


def test_unreadable_file_is_reported(tmp_path):
    path = tmp_path / "air.json"
    path.mkdir()  # a directory where the file should be
    store, report = ParamStore.open(AIR_PARAMS, path)
    assert str(path) in report.problems[0]
    assert store.get("PDA_R_SCAN") == 3.0


def test_protocol_answers_only_its_component_and_refuses_nan():
    proto = ParamProtocol(ParamStore(AIR_PARAMS), system_id=1, component_id=191)
    other = mavlink.MAVLink_param_request_list_message(1, 42)
    assert proto.handle(other) == []
    assert proto.handle(mavlink.MAVLink_param_request_list_message(0, 0)) == []  # system 0 is not ours
    assert proto.handle(mavlink.MAVLink_param_request_list_message(2, 191)) == []
    everyone = proto.handle(mavlink.MAVLink_param_request_list_message(1, 0))
    assert [m.param_index for m in everyone] == list(range(len(AIR_PARAMS)))
    assert {m.param_count for m in everyone} == {len(AIR_PARAMS)}
    nan_set = mavlink.MAVLink_param_set_message(1, 191, b"PDA_ALPHA", float("nan"), MAV_PARAM_TYPE_REAL32)
    value, error, text = proto.handle(nan_set)
    assert text.get_type() == "STATUSTEXT" and "finite" in str(text.text)
    assert error.get_type() == "PARAM_ERROR" and error.error == mavlink.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE
    assert value.param_value == 1.0 and proto.refused == 1
    by_index = proto.handle(mavlink.MAVLink_param_request_read_message(1, 191, b"", 2))
    assert by_index[0].param_id == AIR_PARAMS.at(2).name


def test_a_set_of_the_wrong_type_is_refused_at_once_with_the_current_value():
    refusals = []
    store = ParamStore(AIR_PARAMS)
    proto = ParamProtocol(store, system_id=1, component_id=191, on_refused=lambda n, why: refusals.append(why))
    as_int = mavlink.MAVLink_param_set_message(1, 191, b"PDA_ALPHA", encode_value(3, MAV_PARAM_TYPE_INT32),
                                               MAV_PARAM_TYPE_INT32)
    value, error, text = proto.handle(as_int)
    assert value.param_value == 1.0 and value.param_type == MAV_PARAM_TYPE_REAL32 and store.get("PDA_ALPHA") == 1.0
    assert str(text.text) == "PDA_ALPHA: is REAL32, not INT32" and "INT32" in refusals[0]
    as_float = mavlink.MAVLink_param_set_message(1, 191, b"PDA_OFFB_RETRY", 3.0, MAV_PARAM_TYPE_REAL32)
    value, *_ = proto.handle(as_float)
    assert decode_value(value.param_value, MAV_PARAM_TYPE_INT32) == 5 and store.get("PDA_OFFB_RETRY") == 5


@pytest.mark.parametrize("name, value", [("PDA_R_SCAN", 99.0), ("PDA_R_SEARCH", 5.0), ("PDA_HOVER_TMO", 1e9),
                                         ("PDA_R_DANGER", 4.9), ("PDA_PRELAND_ALT", 19.0)])
def test_every_refusal_reason_fits_a_statustext(name, value):
    proto = ParamProtocol(ParamStore(AIR_PARAMS), system_id=1, component_id=191)
    *_, text = proto.handle(mavlink.MAVLink_param_set_message(1, 191, name.encode(), value, MAV_PARAM_TYPE_REAL32))
    assert text.get_type() == "STATUSTEXT" and len(text.text) <= 50 and name in text.text
    assert not text.text.endswith("~")  # a whole sentence, not a cut one


def test_a_real_gcs_lists_and_sets_parameters_and_the_file_survives_a_restart(tmp_path, udp_port):
    path = tmp_path / "air.json"

    def serve():
        store, _ = ParamStore.open(AIR_PARAMS, path)
        link = MavLink(f"udpin:127.0.0.1:{udp_port}", source_system=1, source_component=AIR_COMPONENT_ID)
        return ParamServer(link, store).start(), link

    server, link = serve()
    gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{udp_port}", source_system=255, source_component=190)
    try:
        gcs.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        assert gcs.wait_heartbeat(timeout=3) is not None
        gcs.target_system, gcs.target_component = 1, AIR_COMPONENT_ID
        gcs.param_fetch_all()
        deadline = time.monotonic() + 5
        while len(gcs.params) < len(AIR_PARAMS) and time.monotonic() < deadline:
            gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.2)
        assert set(gcs.params) == {s.name for s in AIR_PARAMS}
        assert math.isclose(gcs.params["PDA_R_SCAN"], 3.0)
        assert decode_value(gcs.params["PDA_OFFB_RETRY"], MAV_PARAM_TYPE_INT32) == 5

        def set_and_wait(name, value, ptype):
            gcs.param_set_send(name, value, ptype)
            return gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=2,
                                  condition=f"PARAM_VALUE.param_id=='{name}'")

        echo = set_and_wait("PDA_R_SCAN", 4.0, MAV_PARAM_TYPE_REAL32)
        assert echo.param_value == 4.0
        refused = set_and_wait("PDA_R_SCAN", 50.0, MAV_PARAM_TYPE_REAL32)
        assert refused.param_value == 4.0  # old value echoed: refused
        echo = set_and_wait("PDA_OFFB_RETRY", encode_value(9, MAV_PARAM_TYPE_INT32), MAV_PARAM_TYPE_INT32)
        assert decode_value(echo.param_value, MAV_PARAM_TYPE_INT32) == 9
    finally:
        server.stop()
        link.close()
    restarted, _ = ParamStore.open(AIR_PARAMS, path)
    assert restarted.get("PDA_R_SCAN") == 4.0 and restarted.get("PDA_OFFB_RETRY") == 9
    gcs.close()


def test_generated_parameter_reference_is_up_to_date():
    from panodock.harness.params_reference import REFERENCE_PATH, reference_markdown

    assert REFERENCE_PATH.read_text() == reference_markdown(), "run: panodock params doc --write"
