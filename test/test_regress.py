"""`suspension-sil regress`: the recorded run's own controller, fed its recorded measurements
open-loop, gives back the recorded valve commands; another controller or a changed setting fails
with the corner and the size of the difference."""

import json

import numpy as np
import pytest

from metrics.bag import BagWriter
from suspension_sil.cli import main as cli

pytest.importorskip("rclpy")


def _regress(capsys, *args):
    code = cli(["regress", *map(str, args), "--json"])
    return code, json.loads(capsys.readouterr().out)


def test_the_recorded_controller_gives_the_recorded_commands(recorded, capsys):
    code, result = _regress(capsys, recorded["bag"])  # the controller the bag names: sliding
    assert code == 0 and result["passed"] and result["controller"] == "sliding"
    assert result["ticks"] == 1001
    for corner in result["corners"].values():
        assert corner["ticks_compared"] == 1001 and corner["ticks_missing"] == 0
        assert corner["max_valve_diff_m3_s"] < 1e-15 and corner["max_requested_force_diff_N"] < 1e-9


def test_another_controller_fails_naming_each_corner(recorded, capsys, tmp_path):
    code, result = _regress(capsys, recorded["bag"], "--controller", "adaptive", "--out", tmp_path)
    assert code == 1 and not result["passed"]
    diffs = [c["max_valve_diff_m3_s"] for c in result["corners"].values()]
    assert all(d > 1e-9 for d in diffs) and max(diffs) < 1e-3  # same structure, other estimator
    assert json.loads((tmp_path / "regress.json").read_text()) == result


def test_a_changed_setting_fails_and_a_loose_tolerance_passes(recorded, capsys):
    code, result = _regress(capsys, recorded["bag"], "--set", "strut_controller.time_constant=0.02")
    assert code == 1
    worst = max(c["max_valve_diff_m3_s"] for c in result["corners"].values())
    assert _regress(capsys, recorded["bag"], "--set", "strut_controller.time_constant=0.02",
                    "--tolerance", repr(2 * worst))[0] == 0


def test_summary_names_pass_or_fail(recorded, capsys):
    assert cli(["regress", str(recorded["bag"]), "--controller", "skyhook"]) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and all(f"  {c}: max valve difference" in out for c in ("fr", "fl", "rl", "rr"))


def test_a_bag_without_the_controller_topics_is_a_clear_error(recorded, tmp_path, capsys):
    from metrics.bag import read_metadata, read_raw
    path = tmp_path / "road_only.mcap"
    own = read_metadata(recorded["bag"])["suspension_sil"]
    with BagWriter(path, own) as bag:
        bag.add_topic("/road", "sensor_msgs/msg/JointState")
        for m in read_raw(recorded["bag"], ["/road"]):
            bag.write("/road", m.data, m.log_time_ns)
    assert cli(["regress", str(path)]) == 1
    err = capsys.readouterr().err
    assert "/body/odom" in err and "/fr/valve_command" in err and "Traceback" not in err


def test_open_loop_is_deterministic_and_passive_commands_nothing(recorded):
    from suspension_sil.bag_run import bag_config
    from suspension_sil.regress import open_loop, recorded_inputs
    config = bag_config(recorded["bag"])
    inputs = recorded_inputs(recorded["bag"], config)
    ticks, requests, flows = open_loop(config, "passive", inputs)
    assert requests is None and np.all(flows == 0.0) and ticks.size == 1001
    a, b = open_loop(config, "sliding", inputs), open_loop(config, "sliding", inputs)
    assert np.array_equal(a[2], b[2]) and np.array_equal(a[2], inputs.valve[ticks])
