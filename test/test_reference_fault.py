"""A passive twin that reaches an impossible state is a reference that ends there, not the end of
the run (docs/metrics.md): the active run goes on to its end, and Jc, Ja are over the window where
both are valid. Batch simulator and `simulate` command; the graph's is in test_graph_run.py."""

import json
import math

import numpy as np
import pytest

from support import BUMP_ROAD, PASSIVE_ONLY, preset_config
from suspension_config.scenario import scenario_road
from suspension_plant.plant import PlantFault
from suspension_sil.cli import main
from suspension_sil.commands import simulate as simulate_command
from suspension_sil.simulate import evaluate, run, run_passive

DURATION = 1.0


@pytest.fixture(scope="module")
def runs():
    config = preset_config("paper", BUMP_ROAD)
    road = scenario_road(config, DURATION)[None]
    active = run(config, "sliding", road)
    passive, fault = run_passive(preset_config("paper", BUMP_ROAD + PASSIVE_ONLY), road, active.start)
    return config, active, passive, fault


def _rms(x):
    return math.sqrt(float(np.mean(np.square(x))))


def test_the_active_run_goes_on_and_jc_ja_are_over_the_window_before_the_fault(runs):
    config, active, passive, fault = runs
    n, dt = active.traces["heave_acc"].shape[1], active.dt
    assert n == round(DURATION / dt)                              # to the end
    assert fault["t"] == pytest.approx(0.839) and "not finite" in fault["message"]
    assert not fault["message"].startswith("scenario")
    m = passive.traces["heave_acc"].shape[1]
    assert m == round(fault["t"] / dt) - 1                        # ticks 1..m, before t_f
    result = evaluate(config, active, passive, reference_fault=fault)
    assert result["reference_fault"] == fault and result["window_s"] == [0.5, fault["t"]]
    # the reference, by hand: samples k dt, k = 1..m, after the warm-up (sample index >= 0.5 / dt)
    a, p = active.traces, passive.traces
    w = slice(round(0.5 / dt), m)
    assert result["Jc"] == pytest.approx(_rms(a["heave_acc"][0, w]) / _rms(p["heave_acc"][0, w]), rel=1e-12)
    assert result["Ja"] == pytest.approx(_rms(np.hypot(a["roll_acc"][0, w], a["pitch_acc"][0, w]))
                                         / _rms(np.hypot(p["roll_acc"][0, w], p["pitch_acc"][0, w])), rel=1e-12)
    assert result["metrics"]["passive_rms_body_acc_m_s2"] == pytest.approx(_rms(p["heave_acc"][0, w]), rel=1e-12)
    # the active car's own metrics are over its whole run
    assert result["metrics"]["rms_body_acc_m_s2"] == pytest.approx(_rms(a["heave_acc"][0, round(0.5 / dt):]),
                                                                   rel=1e-12)


def test_a_batch_of_several_raises_so_each_runs_alone(runs):
    config, active, _, _ = runs
    roads = np.repeat(scenario_road(config, DURATION)[None], 2, axis=0)
    start = tuple(np.repeat(s, 2, axis=0) for s in active.start)
    with pytest.raises(PlantFault):
        run_passive(preset_config("paper", BUMP_ROAD + PASSIVE_ONLY), roads, start)


def _simulate(tmp_path, monkeypatch, capsys, *sets):
    passive_config = preset_config("paper", BUMP_ROAD + PASSIVE_ONLY + list(sets))
    real = simulate_command.run_passive
    monkeypatch.setattr(simulate_command, "run_passive", lambda config, roads, start: real(passive_config, roads, start))
    args = ["simulate", "--duration", str(DURATION), "--out", str(tmp_path / "o")]
    for s in BUMP_ROAD[1:] + list(sets):
        args += ["--set", s]
    code = main(args + ["--road", "event"])
    out, err = capsys.readouterr()
    text = (tmp_path / "o" / "result.json").read_text()
    return code, out, err, json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in result.json"))


def test_simulate_exits_0_says_so_and_result_json_holds_the_window(runs, tmp_path, monkeypatch, capsys):
    config, active, passive, fault = runs
    code, out, err, result = _simulate(tmp_path, monkeypatch, capsys)
    assert code == 0
    expected = evaluate(config, active, passive, reference_fault=fault)
    assert result["Jc"] == expected["Jc"] and result["Ja"] == expected["Ja"]
    assert result["reference_fault"] == fault and result["window_s"] == [0.5, fault["t"]]
    assert "warning: the passive twin" in err and "0.5-0.839 s only" in err
    assert "over 0.5-0.839 s only" in out
    assert (tmp_path / "o" / "simulate.png").stat().st_size > 10_000


def test_a_fault_within_the_warmup_leaves_null_scores_and_says_why(tmp_path, monkeypatch, capsys):
    code, out, err, result = _simulate(tmp_path, monkeypatch, capsys, "metrics.warmup=0.9")
    assert code == 0
    assert result["Jc"] is None and result["Ja"] is None and result["window_s"] is None
    assert result["reference_fault"]["t"] == pytest.approx(0.839)
    assert result["metrics"]["passive_rms_body_acc_m_s2"] is None and result["metrics"]["rms_body_acc_m_s2"] > 0
    assert "within the 0.9 s warm-up" in err and "Jc, Ja: none" in out


def test_a_graph_report_reads_the_fault_from_the_recorder_or_an_older_bags_twin_process():
    from suspension_sil.report import reference_fault_of
    fault = {"message": "state not finite", "t": 0.839}
    ok = {"/plant": {"values": {"finished": True}}, "/metrics": {"values": {"recorded": {}}}}
    assert reference_fault_of(ok) is None
    assert reference_fault_of({**ok, "/metrics": {"values": {"reference_fault": fault}}}) == fault
    # before the recorder stepped the reference, a plant process /passive/plant said it as plant_fault
    assert reference_fault_of({**ok, "/passive/plant": {"values": {"plant_fault": fault}}}) == fault
    assert reference_fault_of({**ok, "/plant": {"values": {"plant_fault": fault}}}) is None   # not the reference's
