"""The `suspension-sil` command as a user runs it: outputs, schemas, errors. Through `cli.main`,
whose return value `python -m suspension_sil` exits with (a new interpreter would cost more than
most checks), and a run that fails in a real process: its exit status and what it leaves."""

import json
import re
import subprocess
import sys

import pytest

from suspension_sil.cli import main


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "suspension_sil", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def test_simulate_json_has_the_run_schema_and_writes_a_figure(tmp_path, capsys):
    assert main(["simulate", "--duration", "1.5", "--json", "--out", str(tmp_path / "o")]) == 0
    result = json.loads(capsys.readouterr().out)
    assert {"Jc", "Ja", "metrics"} <= result.keys()
    assert len(result["metrics"]["rms_dyn_tyre_load_N"]) == 4
    assert (tmp_path / "o" / "simulate.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "o" / "result.json").read_text())["Jc"] == result["Jc"]


def test_sweep_quick_json_reports_where_each_controller_beats_passive(tmp_path, capsys):
    assert main(["sweep", "--quick", "--json", "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr()
    data = json.loads(out.out)
    for name in ("sliding", "adaptive"):
        entry = data["controllers"][name]
        assert len(entry["power"]) == 4 and len(entry["Jc"]) == 4 and len(entry["Ja_seeds"]) == 1
        assert "beats_passive" in entry and entry["beats_passive_decades"] >= 0.0
        if entry["beats_passive"] is not None:
            low, high = entry["beats_passive"]
            inside = [p for p in entry["power"] if low <= p <= high]
            assert all(entry["Jc"][entry["power"].index(p)] < 1 for p in inside)
    assert "100.0%" in out.err  # the progress bar went to the end
    lines = (tmp_path / "o" / "sweep.csv").read_text().splitlines()
    assert len(lines) == 1 + 2 * 4
    assert (tmp_path / "o" / "Jc.png").exists() and (tmp_path / "o" / "Ja.png").exists()


def test_stability_json_has_the_papers_keys(capsys):
    assert main(["stability", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert {"equilibrium", "eigenvalues", "eigenvalues_without_mass_division", "paper_eigenvalues", "notes"} <= report.keys()
    assert report["paper_eigenvalues"][0][0] == pytest.approx(-755.0125660, rel=1e-8)


@pytest.mark.parametrize("args, message", [
    (("--set", "vehicle.body_mas=1800"), "vehicle.body_mas: unknown key; did you mean 'vehicle.body_mass'"),
    (("--set", "strut.stroke_max=-1"), "strut.stroke_max: must be > 0"),
    (("--params-file", "missing.yaml"), "missing.yaml"),
])
def test_bad_configuration_is_refused_naming_the_key_or_file(tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--duration", "0.1", *args]) == 2
    assert message in capsys.readouterr().err


def test_a_run_that_reaches_an_impossible_state_stops_and_keeps_what_ran(tmp_path):
    """A 10 g wheel on the paper car's locked oil columns is a mode far beyond what the fixed step
    can follow (the hysteresis is off, whose step control would shorten the steps): the state
    runs away, and the command exits non-zero naming corner, variable and time, and leaves the
    figure of the run so far and the reason."""
    out = cli("simulate", "--duration", "1", "--set", "vehicle.wheel_mass=0.01", "--set", "hysteresis.gamma=0.0",
              "--set", "hysteresis.alpha=0.0", "--out", "o", cwd=tmp_path)
    assert out.returncode == 3
    assert re.search(r"corner \d: state \w+ is not finite at t = ", out.stderr), out.stderr
    kept = json.loads((tmp_path / "o" / "result.json").read_text())
    assert "corner" in kept["fault"] and kept["controller"] == "sliding"
    assert (tmp_path / "o" / "simulate.png").stat().st_size > 10_000


def test_run_gives_the_plants_their_node_local_timeouts_set_with_set(tmp_path, capsys, monkeypatch):
    # stops at the launch, so no node starts: what the plants would get is the plan's --ros-args
    import suspension_ros.launch as launcher
    plans = []

    def no_launch(plan, *args, **kwargs):
        plans.append(plan)
        raise launcher.LaunchError("not started by this test")

    monkeypatch.setattr(launcher, "launch", no_launch)
    code = main(["run", "--duration", "1", "--set", "plant.input_timeout=5", "--set", "plant.startup_timeout=12.5",
                 "--set", "plant.substeps=2", "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 1 and "not started by this test" in capsys.readouterr().err
    given = {}
    for spec in plans[0]:
        pairs = zip(spec.ros_args, spec.ros_args[1:])
        given[spec.fqn] = dict(v.split(":=", 1) for flag, v in pairs if flag == "-p" and v.split(":=")[0] in
                               ("input_timeout", "startup_timeout", "substeps"))
    assert given["/plant"] == {"input_timeout": "5.0", "startup_timeout": "12.5"}
    assert not any(given[n] for n in given if n != "/plant")
    # the configuration's plant keys stay in params.yaml, which has no node-local key
    params = (tmp_path / "o" / "params.yaml").read_text()
    assert "substeps: 2" in params and "input_timeout" not in params
