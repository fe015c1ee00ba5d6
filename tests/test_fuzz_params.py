"""Fuzzing the parameter server and parameter files (hypothesis).

PARAM_* messages (built field by field, and corpus frames mutated on the wire) never raise, every
answer packs into a valid frame, and the store never holds a value its table refuses. Parameter
files of any content load without raising: good values are taken, bad ones reported, an
unreadable file moved aside. Seeds: ``tests/fuzz_corpus/param_messages`` and ``.../params``.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from air.parameters import AIR_PARAMS
from panodock.dialect import mavlink
from panodock.params import ParamError, ParamStore
from panodock.params.protocol import ParamProtocol
from panodock.params.store import FILE_FORMAT

LONG_RUN = "PANODOCK_FUZZ_EXAMPLES" in os.environ
EXAMPLES = int(os.environ.get("PANODOCK_FUZZ_EXAMPLES", "100"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=not LONG_RUN, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
CORPUS = Path(__file__).with_name("fuzz_corpus")
MESSAGE_SEEDS = [bytes.fromhex(p.read_text().strip()) for p in sorted((CORPUS / "param_messages").glob("*.hex"))]
FILE_SEEDS = [p.read_bytes() for p in sorted((CORPUS / "params").glob("*.json"))]
NAMES = [spec.name for spec in AIR_PARAMS]


def _check_store(store: ParamStore) -> None:
    for spec in AIR_PARAMS:
        value = store.get(spec.name)
        assert spec.coerce(value) == value, (spec.name, value)  # in range, right type, allowed value


def _packs(msg) -> None:
    encoder = mavlink.MAVLink(None, srcSystem=1, srcComponent=191)
    frame = msg.pack(encoder)
    decoder = mavlink.MAVLink(None)
    assert [m.get_type() for m in decoder.parse_buffer(frame)] == [msg.get_type()]


param_ids = st.one_of(
    st.sampled_from(NAMES),
    st.sampled_from(NAMES).map(lambda n: n[:-1]),
    st.text(alphabet=st.characters(min_codepoint=1, max_codepoint=127), max_size=16),
    st.just("PDA_OFFB_BACKOFF"),
)
float32s = st.floats(width=32, allow_nan=True, allow_infinity=True, allow_subnormal=False)
targets = st.sampled_from([(1, 191), (0, 0), (1, 0), (0, 191), (2, 191), (1, 1)])
messages = st.one_of(
    st.builds(lambda t: mavlink.MAVLink_param_request_list_message(*t), targets),
    st.builds(lambda t, pid, index: mavlink.MAVLink_param_request_read_message(t[0], t[1], pid.encode(), index),
              targets, param_ids, st.integers(-32768, 32767)),
    st.builds(lambda t, pid, value, kind: mavlink.MAVLink_param_set_message(t[0], t[1], pid.encode(), value, kind),
              targets, param_ids, float32s, st.sampled_from([6, 9, 0, 1, 2, 5, 7, 8, 10, 255])),
)


@FUZZ
@given(st.lists(messages, min_size=1, max_size=12))
def test_param_messages_never_raise_and_never_store_a_refused_value(msgs):
    store = ParamStore(AIR_PARAMS, None)
    protocol = ParamProtocol(store, system_id=1, component_id=191)
    for msg in msgs:
        wire = mavlink.MAVLink(None).parse_buffer(msg.pack(mavlink.MAVLink(None, srcSystem=255, srcComponent=190)))
        replies = protocol.handle(wire[0])
        for reply in replies:
            _packs(reply)
        _check_store(store)
        if msg.get_type() == "PARAM_REQUEST_LIST" and replies:
            assert [r.param_index for r in replies] == list(range(len(AIR_PARAMS)))


def _flip(args: tuple[bytes, list[tuple[int, int]]]) -> bytes:
    data, flips = args
    buf = bytearray(data)
    for pos, xor in flips:
        buf[pos % len(buf)] ^= xor or 1
    return bytes(buf)


wire_frames = st.one_of(
    st.sampled_from(MESSAGE_SEEDS),
    st.tuples(st.sampled_from(MESSAGE_SEEDS), st.lists(st.tuples(st.integers(0, 80), st.integers(0, 255)),
                                                       min_size=1, max_size=3)).map(_flip),
    st.binary(max_size=80),
)


@FUZZ
@given(st.lists(wire_frames, min_size=1, max_size=6))
def test_param_frames_mutated_on_the_wire(frames):
    store = ParamStore(AIR_PARAMS, None)
    protocol = ParamProtocol(store, system_id=1, component_id=191)
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    for frame in frames:
        for msg in parser.parse_buffer(frame) or []:
            if msg.get_type() == "BAD_DATA":
                continue
            for reply in protocol.handle(msg):
                _packs(reply)
        _check_store(store)


def _json_values():
    scalars = st.one_of(st.none(), st.booleans(), st.integers(-2**40, 2**40), st.floats(allow_nan=False, allow_subnormal=False),
                        st.text(max_size=12), st.sampled_from(NAMES))
    return st.recursive(scalars, lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.one_of(st.sampled_from(NAMES), st.text(max_size=8)),
                                                     inner, max_size=5)), max_leaves=12)


param_files = st.one_of(
    st.sampled_from(FILE_SEEDS),
    st.binary(max_size=200),
    st.tuples(st.sampled_from(FILE_SEEDS), st.integers(0, 200)).map(lambda a: a[0][:a[1]]),
    st.dictionaries(st.sampled_from(NAMES), _json_values(), max_size=6).map(
        lambda params: json.dumps({"format": FILE_FORMAT, "unit": "air", "params": params}).encode()),
    _json_values().map(lambda v: json.dumps({"format": FILE_FORMAT, "unit": "air", "params": v}).encode()),
    _json_values().map(lambda v: json.dumps(v).encode()),
)


@FUZZ
@given(param_files)
def test_any_parameter_file_loads_without_raising(tmp_path_factory, content):
    folder = tmp_path_factory.mktemp("params")
    path = folder / "air.json"
    path.write_bytes(content)
    store, report = ParamStore.open(AIR_PARAMS, path)
    _check_store(store)
    if report.unreadable:  # unreadable: left untouched, defaults used, the path reported
        assert path.read_bytes() == content
        assert store.snapshot() == AIR_PARAMS.defaults() and str(path) in report.problems[0]
    else:
        body = json.loads(content)
        loaded = [n for n, v in body["params"].items() if n in AIR_PARAMS and _accepted(n, v)]
        assert report.loaded == len(loaded)
        assert len(report.problems) == len(body["params"]) - len(loaded)


def _accepted(name: str, value: object) -> bool:
    try:
        AIR_PARAMS[name].coerce(value)
    except ValueError:
        return False
    return True


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(NAMES), st.one_of(st.floats(-1e4, 1e4, allow_subnormal=False), st.integers(-5, 300))),
                min_size=1, max_size=8))
def test_saved_values_come_back_exactly_after_a_restart(tmp_path_factory, changes):
    path = tmp_path_factory.mktemp("params") / "air.json"
    store, _ = ParamStore.open(AIR_PARAMS, path)
    for name, value in changes:
        if _accepted(name, value):
            try:
                store.set(name, value)
            except ParamError:  # a rule between parameters: refused, nothing saved
                assert store.problems_if(name, AIR_PARAMS[name].coerce(value))
    again, report = ParamStore.open(AIR_PARAMS, path)
    assert report.problems == ()
    assert again.snapshot() == store.snapshot()
    assert all(math.isfinite(float(v)) for v in again.snapshot().values())
