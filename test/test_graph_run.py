"""The ROS 2 graph against the batch simulator: a 1 s lockstep run, multi-process and composed.

Each graph runs in a ROS domain of its own with localhost discovery, and every process it
started is gone when the launcher returns.
"""

import math
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("rclpy")

from support import BUMP_ROAD, PASSIVE_ONLY, alive, preset_config  # noqa: E402
from suspension_bag import message_class  # noqa: E402
from suspension_config.scenario import scenario_road  # noqa: E402
from suspension_ros import topics as T  # noqa: E402
from suspension_ros.launch import graph_env, graph_plan, launch  # noqa: E402
from suspension_sil.commands.report import offline_report  # noqa: E402
from suspension_sil.report import build_report  # noqa: E402
from suspension_sil.simulate import evaluate, run, run_passive  # noqa: E402

DURATION = 1.0
CONTROLLER = "sliding"


def _config(*sets):
    return preset_config("paper", ["road_generator.kind=paper", "road_generator.power=0.01", "road_generator.seed=1",
                                   *sets])


def _graph_run(tmp_path_factory, domain, composed, realtime=False, sets=(), duration=DURATION, extra=(),
               progress=None):
    out = tmp_path_factory.mktemp("composed" if composed else "multi")
    config = _config(*sets)
    (out / "params.yaml").write_text(config.to_ros_yaml())
    plan = graph_plan(CONTROLLER, duration, out / "params.yaml", out / "run.mcap", realtime=realtime, extra=extra)
    launched = launch(plan, str(out), domain, composed=composed, timeout=120, progress=progress)
    mode = "realtime" if realtime else "lockstep"
    report = build_report(out / "run.mcap", config, CONTROLLER, mode, launched["nodes"], duration)
    return {"out": out, "config": config, "launched": launched, "report": report}


@pytest.fixture(scope="module")
def multi(tmp_path_factory, ros_domain):
    return _graph_run(tmp_path_factory, ros_domain(), False)


@pytest.fixture(scope="module")
def composed(tmp_path_factory, ros_domain):
    return _graph_run(tmp_path_factory, ros_domain(), True)


def _batch(duration=DURATION):
    """The batch simulator's run of the graph runs' scenario: (active run, its evaluation)."""
    config = _config()
    road = scenario_road(config, duration)[None]
    active = run(config, CONTROLLER, road)
    passive = run(config, "passive", road, start=active.start)
    return active, evaluate(config, active, passive)


@pytest.fixture(scope="module")
def batch():
    return _batch()


def test_every_process_is_gone(multi, composed):
    for run_ in (multi, composed):
        assert run_["launched"]["pids"]
        assert not [pid for pid in run_["launched"]["pids"] if alive(pid)]
        assert not run_["launched"]["dead"]


def _close(a, b, rel=1e-9):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.allclose(a, b, rtol=rel, atol=rel * max(1e-300, float(np.max(np.abs(b)))))


def test_lockstep_equals_batch(multi, batch):
    active, expected = batch
    got = multi["report"]
    assert math.isclose(got["Jc"], expected["Jc"], rel_tol=1e-9)
    assert math.isclose(got["Ja"], expected["Ja"], rel_tol=1e-9)
    assert set(got["metrics"]) == set(expected["metrics"])
    for key, value in expected["metrics"].items():
        assert _close(got["metrics"][key], value), key
    assert _close(got["traces"]["heave_acc"][1:], active.traces["heave_acc"][0])
    assert _close(got["traces"]["roll_acc"][1:], active.traces["roll_acc"][0])
    assert _close(got["traces"]["pitch_acc"][1:], active.traces["pitch_acc"][0])
    assert got["faults"] == []


def test_bag_deserialises_into_declared_types(multi):
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message
    declared = {t.name: t.type for t in T.topics(multi["launched"]["nodes"])}
    counts = {}
    with open(multi["out"] / "run.mcap", "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        for schema, channel, message in reader.iter_messages():
            assert schema.name == declared[channel.topic].replace("/msg/", "/msg/")
            cls = message_class(schema.name)
            assert isinstance(deserialize_message(message.data, cls), cls)
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert set(counts) == set(declared) - {T.CONTROLLER_SWAP}   # every topic has messages but the swaps: none
    metadata = {}
    with open(multi["out"] / "run.mcap", "rb") as f:
        for record in make_reader(f).iter_metadata():
            metadata.setdefault(record.name, {}).update(record.metadata)
    own = metadata["suspension_sil"]
    assert own["seed"] == "1" and own["version"] and "ros__parameters" in own["parameters"]


def test_nothing_dropped(multi, composed):
    n = int(round(DURATION * multi["config"].shared["control_rate_hz"]))
    for run_ in (multi, composed):
        topics = run_["report"]["topics"]
        for name, entry in topics.items():
            assert entry["expected"] == entry["recorded"], (name, entry)
        for t in T.topics(run_["launched"]["nodes"]):
            if t.per_tick:
                assert topics[t.name]["recorded"] == n + 1, t.name


def test_lockstep_bags_are_in_sim_time_with_the_receive_time_as_publish_time(multi, composed):
    from suspension_bag import read_raw
    for run_ in (multi, composed):
        raw = list(read_raw(run_["out"] / "run.mcap"))
        for m in raw:
            if m.topic not in (T.DIAGNOSTICS, T.CONTROLLER_SWAP):
                assert m.log_time_ns == T.raw_stamp_ns(m.data), m.topic   # a message at its own tick
        logs = [m.log_time_ns for m in raw]
        assert min(logs) == 0 and max(logs) == round(DURATION * 1e9)     # 1 s long, as the run was
        publish = [m.publish_time_ns for m in raw]
        assert min(publish) > 1.6e18 and (max(publish) - min(publish)) * 1e-9 < 600   # the wall clock


def test_composed_equals_multi_process(multi, composed):
    a, b = multi["report"], composed["report"]
    assert a["Jc"] == b["Jc"] and a["Ja"] == b["Ja"] and a["metrics"] == b["metrics"]
    for key in ("heave_acc", "roll_acc", "pitch_acc", "stroke", "tyre_force", "valve_flow", "passive_acc"):
        assert np.array_equal(a["traces"][key], b["traces"][key], equal_nan=True), key


def _plain(value):
    """A decoded message as nested plain values, the same for rclpy's classes and rosbags' dataclasses
    (a byte as its int, sequences and arrays as lists, NaN as the string "nan")."""
    import dataclasses
    if hasattr(value, "get_fields_and_field_types"):
        return {name: _plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if dataclasses.is_dataclass(value):  # ROS field names are lower case; rosbags adds __msgtype__ and constants
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if f.name.islower() and not f.name.startswith("_")}
    if isinstance(value, bytes) and len(value) == 1:
        return value[0]
    if isinstance(value, (list, tuple, np.ndarray)) or type(value).__name__ == "array":
        return [_plain(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return "nan" if math.isnan(value) else float(value)
    return int(value) if isinstance(value, (bool, np.integer)) else value


def test_an_independent_reader_decodes_every_message_of_both_modes(multi, composed):
    """rosbags (its own CDR decoder, typed from the bag's schemas) reads every message of a
    multi-process and of a composed bag, each the exact CDR size, and decodes what rclpy decodes."""
    from rosbags.highlevel import AnyReader

    from suspension_bag import bag_info, read_messages, read_raw
    for run_ in (multi, composed):
        path = run_["out"] / "run.mcap"
        ours = {(r.topic, r.data): m.message for r, m in zip(read_raw(path), read_messages(path))}
        counts, compared = {}, 0
        with AnyReader([path]) as reader:
            for i, (connection, _, raw) in enumerate(reader.messages()):
                decoded = reader.deserialize(raw, connection.msgtype)  # raises on a size mismatch
                first = connection.topic not in counts
                counts[connection.topic] = counts.get(connection.topic, 0) + 1
                if first or i % 50 == 0:  # every topic, and a sample of ticks
                    assert _plain(decoded) == _plain(ours[(connection.topic, bytes(raw))]), connection.topic
                    compared += 1
        assert counts == {name: t["count"] for name, t in bag_info(path)["topics"].items() if t["count"]}
        assert compared > 300


def test_bad_parameter_stops_a_node_with_its_reason(ros_domain):
    env = graph_env(ros_domain())
    proc = subprocess.run([sys.executable, "-m", "suspension_ros.nodes.plant", "--ros-args", "-p", "substeps:=0"],
                          env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0
    assert "substeps" in proc.stderr and "out of range" in proc.stderr and "Min: 1" in proc.stderr


def test_real_time_paces_to_the_wall_clock_and_reports_its_timing(tmp_path_factory, ros_domain):
    # 500 Hz composed: a rate this graph can hold; the checks do not depend on how well it holds it
    # (a command counts as stale after 1 s, not 50 ms, so only a tick without any command is a fault)
    rt = _graph_run(tmp_path_factory, ros_domain(), True, realtime=True, sets=("control_rate_hz=500",), duration=0.6,
                    extra=[("/plant", ["-p", "command_stale_time:=1.0"])])
    report = rt["report"]
    assert report["mode"] == "realtime"
    assert report["real_time_factor"] <= 1.02  # never ahead of the wall clock (start-up excluded)
    timing = report["timing"]
    assert timing["jitter_max_s"] >= timing["jitter_p99_s"] >= 0 and isinstance(timing["deadline_misses"], int)
    assert all(v["expected"] == v["recorded"] for v in report["topics"].values()), report["topics"]
    ticks = round(0.6 * 500)
    assert report["topics"]["/clock"]["recorded"] == ticks + 1
    assert report["faults"] == []   # tick 0 waited for its commands: no corner starts passive
    from suspension_bag import read_raw
    assert all(m.log_time_ns == m.publish_time_ns > 1.6e18 for m in read_raw(rt["out"] / "run.mcap"))  # wall


def test_a_passive_twin_that_faults_ends_the_comparison_not_the_run(tmp_path_factory, ros_domain):
    # the recorder's `reference` settings reach the passive reference alone, as support.PASSIVE_ONLY's
    # batch twin
    overlay = [("/metrics", ["-p", f"reference:={';'.join(PASSIVE_ONLY)}"])]
    got = _graph_run(tmp_path_factory, ros_domain(), False, sets=BUMP_ROAD, extra=overlay)
    assert not got["launched"]["dead"]
    config = _config(*BUMP_ROAD)
    road = scenario_road(config, DURATION)[None]
    active = run(config, CONTROLLER, road)
    passive, fault = run_passive(_config(*BUMP_ROAD, *PASSIVE_ONLY), road, active.start)
    expected = evaluate(config, active, passive, reference_fault=fault)
    for report in (got["report"], offline_report(got["out"] / "run.mcap")):
        assert report["reference_fault"] == fault                       # message and time, as the batch twin's
        assert report["window_s"] == [0.5, fault["t"]]
        assert math.isclose(report["Jc"], expected["Jc"], rel_tol=1e-9)
        assert math.isclose(report["Ja"], expected["Ja"], rel_tol=1e-9)
        for key, value in expected["metrics"].items():
            assert _close(report["metrics"][key], value), key
        assert report["node_status"]["/metrics"]["level"] == 1 and "passive reference" in \
            report["node_status"]["/metrics"]["message"]
    # the active run went to its end, nothing dropped; the twin published up to its fault only
    topics = got["report"]["topics"]
    assert all(entry["expected"] == entry["recorded"] for entry in topics.values()), topics
    n = round(DURATION * config.shared["control_rate_hz"])
    assert topics["/body/accel"]["recorded"] == n + 1
    assert topics["/passive/body/accel"]["recorded"] == round(fault["t"] * 1000)   # ticks 0..t_f - dt
