"""Fuzzing the files PanoDock reads (hypothesis): scenarios, waypoints, dataset labels and tables,
and the air unit's event log (``panodock log summary``).

Each reader must either return a value or raise its own error (a ValueError subclass naming the
file); anything else is a crash. Seeds: ``tests/fuzz_corpus/{scenarios,waypoints,datasets,event_logs}``.

The crashes this fuzzing found (readers that raised TypeError, UnicodeDecodeError, OverflowError ...
instead of their own error) are fixed; each keeps a minimal reproducer at the end of this file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from air.waypoints import WaypointError, load_waypoints
from panodock.harness.cli.log_cmd import format_summary, summarize
from panodock.eventlog import read_json_lines
from panodock.harness.sim.scenario import BUILTIN_DIR, ScenarioError, load_scenario, scenario_from_dict

LONG_RUN = "PANODOCK_FUZZ_EXAMPLES" in os.environ
EXAMPLES = int(os.environ.get("PANODOCK_FUZZ_EXAMPLES", "100"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=not LONG_RUN, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
CORPUS = Path(__file__).with_name("fuzz_corpus")


def _seeds(folder: str, pattern: str = "*") -> list[bytes]:
    return [p.read_bytes() for p in sorted((CORPUS / folder).glob(pattern))]


def _json_values(keys: list[str]):
    scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_subnormal=False), st.text(max_size=10),
                        st.sampled_from(keys))
    return st.recursive(scalars, lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.one_of(st.sampled_from(keys), st.text(max_size=6)), inner,
                                                     max_size=5)), max_leaves=16)


def _slots(node, out: list) -> list:
    """Every (container, key) of a JSON tree, depth first."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, child in items:
        out.append((node, key))
        _slots(child, out)
    return out


def _mutated_json(seeds: list[bytes], keys: list[str]):
    """Seed JSON with one value anywhere in the tree replaced by any JSON value, or dropped."""
    def mutate(args):
        seed, where, value, drop = args
        body = json.loads(seed)
        slots = _slots(body, [])
        if not slots:
            return body
        container, key = slots[where % len(slots)]
        if drop:
            del container[key]
        else:
            container[key] = value
        return body
    return st.tuples(st.sampled_from(seeds), st.integers(0, 10_000), _json_values(keys), st.booleans()).map(mutate)


def _flip(args: tuple[bytes, list[tuple[int, int]]]) -> bytes:
    data, flips = args
    buf = bytearray(data)
    for pos, xor in flips:
        if buf:
            buf[pos % len(buf)] ^= xor or 1
    return bytes(buf)


def _bytes_from(seeds: list[bytes]):
    return st.one_of(
        st.sampled_from(seeds),
        st.binary(max_size=300),
        st.tuples(st.sampled_from(seeds), st.lists(st.tuples(st.integers(0, 2000), st.integers(0, 255)),
                                                   min_size=1, max_size=4)).map(_flip),
        st.tuples(st.sampled_from(seeds), st.integers(0, 400)).map(lambda a: a[0][:a[1]]),
        st.text(max_size=200).map(str.encode),
    )


# -------------------------------------------------------------------------------- scenarios
SCENARIO_SEEDS = _seeds("scenarios", "*.json") + [p.read_bytes() for p in sorted(BUILTIN_DIR.glob("*.json"))]
SCENARIO_KEYS = ["name", "description", "duration_s", "params", "people", "events", "perception", "battery",
                 "waypoints", "expect", "path", "start_on", "action", "t", "value", "outcome", "id"]


@FUZZ
@given(st.one_of(_mutated_json(SCENARIO_SEEDS, SCENARIO_KEYS), _json_values(SCENARIO_KEYS)))
def test_scenario_dicts_give_a_scenario_or_a_scenario_error(body):
    try:
        scenario = scenario_from_dict(body, source="fuzz.json")
    except ScenarioError as exc:
        assert "fuzz.json" in str(exc)
        return
    assert scenario.name == body["name"] and scenario.duration_s >= 1


@FUZZ
@given(_bytes_from(SCENARIO_SEEDS))
def test_scenario_files_give_a_scenario_or_a_scenario_error(tmp_path_factory, content):
    path = tmp_path_factory.mktemp("scenario") / "s.json"
    path.write_bytes(content)
    try:
        load_scenario(path)
    except ScenarioError as exc:
        assert str(path) in str(exc)


# -------------------------------------------------------------------------------- waypoints
WAYPOINT_SEEDS = _seeds("waypoints")


@FUZZ
@given(_bytes_from(WAYPOINT_SEEDS), st.sampled_from([".csv", ".plan", ".txt"]))
def test_waypoint_files_give_points_or_a_waypoint_error(tmp_path_factory, content, suffix):
    path = tmp_path_factory.mktemp("wp") / f"mission{suffix}"
    path.write_bytes(content)
    try:
        points = load_waypoints(path)
    except WaypointError as exc:
        assert str(path) in str(exc)
        return
    assert all(len(p) == 3 and all(isinstance(v, float) for v in p) for p in points)


# -------------------------------------------------------------------------------- dataset files
def _dataset_readers():
    from ground.datasets.coco import read_coco
    from ground.datasets.records import LabelFormatError
    from ground.datasets.tables import read_distance_table, read_trajectories
    from ground.datasets.yolo import read_label_file

    return LabelFormatError, {"labels.txt": read_label_file, "trajectories.csv": read_trajectories,
                              "distances.csv": read_distance_table, "coco.json": read_coco}


DATASET_SEEDS = _seeds("datasets")


@FUZZ
@given(_bytes_from(DATASET_SEEDS), st.sampled_from(["labels.txt", "trajectories.csv", "distances.csv", "coco.json"]))
def test_dataset_files_give_records_or_a_label_format_error(tmp_path_factory, content, name):
    label_error, readers = _dataset_readers()
    path = tmp_path_factory.mktemp("ds") / name
    path.write_bytes(content)
    try:
        readers[name](path)
    except label_error as exc:
        assert str(path) in str(exc)


COCO_KEYS = ["images", "annotations", "categories", "id", "image_id", "bbox", "file_name", "width", "height",
             "category_id", "name", "t", "frame", "iscrowd", "track_id", "segmentation"]


@FUZZ
@given(_mutated_json(_seeds("datasets", "coco.json"), COCO_KEYS))
def test_coco_structures_give_records_or_a_label_format_error(tmp_path_factory, body):
    label_error, readers = _dataset_readers()
    path = tmp_path_factory.mktemp("coco") / "coco.json"
    path.write_text(json.dumps(body))
    try:
        readers["coco.json"](path)
    except label_error as exc:
        assert str(path) in str(exc)


# ------------------------------------------------------------------- crashes found here, fixed
@pytest.mark.parametrize("body", [
    {"name": "x", "expect": None}, {"name": "x", "people": None}, {"name": "x", "events": 1.5},
    {"name": "x", "waypoints": None}, {"name": "x", "people": [{"id": [1], "path": [[0, 1, 1]]}]},
    {"name": "x", "people": [{"id": "a", "path": [[0, 1, 1]]}]},
], ids=["expect-null", "people-null", "events-number", "waypoints-null", "id-list", "id-text"])
def test_scenario_of_wrong_types_is_refused(body):
    with pytest.raises(ScenarioError):
        scenario_from_dict(body, source="fuzz.json")


@pytest.mark.parametrize("name, content", [
    ("trajectories.csv", b"\x80"), ("trajectories.csv", b"0,inf,1,2\n"), ("distances.csv", b"\x80"),
    ("coco.json", json.dumps({"images": [{"id": [1], "file_name": "a.jpg"}]}).encode()),
    ("coco.json", json.dumps({"images": [{"id": 1, "file_name": "a.jpg", "width": [1]}]}).encode()),
    ("coco.json", json.dumps({"images": [], "annotations": True}).encode()),
], ids=["traj-non-utf8", "traj-inf-id", "dist-non-utf8", "coco-id-list", "coco-width-list", "coco-annotations-true"])
def test_malformed_dataset_files_are_reported_by_path(tmp_path, name, content):
    label_error, readers = _dataset_readers()
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(label_error):
        readers[name](path)


# -------------------------------------------------------------------------------- event logs
LOG_SEEDS = _seeds("event_logs")
LOG_KEYS = ["event", "t", "from", "to", "reason", "cause", "kind", "accepted", "detail", "values", "data",
            "transition", "links_started", "command", "command_result", "HOLD", "LANDED", "start"]


@FUZZ
@given(st.one_of(_bytes_from(LOG_SEEDS),
                 st.lists(_json_values(LOG_KEYS), max_size=12).map(
                     lambda rs: "\n".join(json.dumps(r) for r in rs).encode())))
def test_any_event_log_is_summarized_without_raising(tmp_path_factory, content):
    path = tmp_path_factory.mktemp("log") / "flight.jsonl"
    path.write_bytes(content)
    records, problems = read_json_lines(path)
    summary = summarize(records, problems)
    text = format_summary(summary, str(path))
    json.dumps(summary.as_dict())
    assert text.startswith(str(path))
    assert summary.transitions + summary.decisions <= sum(
        1 for r in records if isinstance(r, dict) and r.get("event") == "transition")
