"""The plant's run tick by tick (suspension_ros.plant_run) without ROS: what happens in which order,
that tick k steps with the commands of tick k and road sample k+1, and what a long wait says; the
passive reference the recorder steps (`PassiveReference`) against the batch simulator's twin."""

import numpy as np
import pytest

from support import preset_config
from suspension_config.scenario import scenario_road
from suspension_controller.closed_loop import closed_loop_equilibrium
from suspension_plant import model as m
from suspension_plant import parameters as P
from suspension_plant.plant import Plant
from suspension_ros.command_selector import CommandSelector
from suspension_ros.lockstep import Lockstep
from suspension_ros.plant_run import FINISHED, Applied, Outputs, PassiveReference, PlantRun
from suspension_sil.simulate import run, run_passive

DT, SUBSTEPS = 1e-3, 3
ROAD = np.array([[0.0, 0.0, 0.0, 0.0], [1e-3, 0.0, -1e-3, 2e-3], [2e-3, 1e-3, 0.0, 0.0], [0.0, 3e-3, 1e-3, 0.0]])
FLOWS = [(1e-4, -2e-4, 3e-4, 0.0), (-1e-4, 5e-5, 0.0, 2e-4)]


@pytest.fixture(scope="module")
def config():
    return preset_config("paper")


def _run(config, n=2, **options):
    sel = CommandSelector(["sliding"], "sliding", DT, config.shared["valve.max_flow"])
    return PlantRun(config, "sliding", SUBSTEPS, Lockstep(n, DT, sel, **options))


def _events(run, now=0.0):
    return list(run.ticks(lambda: now))


def _speak(run, k, flows):
    for i, flow in enumerate(flows):
        run.gate.command(0, i, k, flow, 0.0)


def test_each_tick_steps_with_its_commands_and_the_next_road_sample_then_the_run_finishes(config):
    run = _run(config)
    assert _events(run) == [] and run.plant is None             # nothing before road sample 0
    for k, heights in enumerate(ROAD[:3]):
        run.gate.road_sample(k, heights, 0.0)
    assert _events(run) == [Outputs(())]                        # tick 0's outputs, then it waits for its commands
    assert _events(run) == []
    _speak(run, 0, FLOWS[0])
    first = _events(run)
    assert [type(e) for e in first] == [Applied, Outputs] and first[0].commands.u == FLOWS[0]
    _speak(run, 1, FLOWS[1])
    assert [type(e) for e in _events(run)] == [Applied, Outputs] and run.gate.k == 2
    _speak(run, 2, FLOWS[0])                                    # the last outputs answered: the end
    assert _events(run) == [FINISHED]
    # the same car stepped by hand: command k over [t_k, t_k+1], the road moving to sample k+1
    x0, f0, _ = closed_loop_equilibrium(config, "sliding", ROAD[0])
    by_hand = Plant(P.pack(config.shared), x0, f0, ROAD[:1], DT, SUBSTEPS)
    for k, flows in enumerate(FLOWS):
        by_hand.step(np.array([flows]), ROAD[k + 1][None])
    np.testing.assert_array_equal(run.plant.outputs, by_hand.outputs)


def test_a_long_wait_is_said_once_every_10_s_naming_the_nodes_waited_for(config):
    run = _run(config)
    run.gate.road_sample(0, ROAD[0], 0.0)
    run.gate.road_sample(1, ROAD[1], 0.0)
    _events(run)                                                # tick 0 out at steady time 0: it waits from then
    names = lambda corners: [f"/{'abcd'[i]}/strut" for _, i in corners]  # noqa: E731
    assert run.look(5.0, names) == (None, None)                 # not before 10 s
    silent, said = run.look(10.2, names)
    assert silent is None and said == "t = 0.0000 s has waited 10 s for commands of /a/strut, /b/strut, " \
        "/c/strut, /d/strut"
    assert run.look(10.3, names) == (None, None)                # once per 10 s of the wait
    assert run.look(20.1, names)[1].startswith("t = 0.0000 s has waited 20 s")


def test_an_input_silent_past_input_timeout_is_named(config):
    run = _run(config, input_timeout=2.0)
    run.gate.road_sample(0, ROAD[0], 0.0)
    _events(run)
    _speak(run, 0, FLOWS[0])
    assert run.look(1.9, list) == (None, None)
    assert run.look(2.1, list) == ("road sample 1 (is road_generator running?)", None)


def _reference(config, reference_config, road):
    """The heave, roll and pitch accelerations of ticks 1..n the recorder's reference gives on
    `road` (stepped by `reference_config`, started where the run of `config` starts), and it."""
    ref = PassiveReference(reference_config, config, "sliding", config.nodes["plant"]["substeps"], road.shape[0] - 1)
    out = []
    for k, heights in enumerate(road):
        y = ref.road_sample(k, heights, DT)
        out.append(None if y is None else y.copy())  # the plant's outputs array: the next step overwrites it
    assert out[0] is not None
    acc = [(y[m.Y_HEAVE_ACC], y[m.Y_ROLL_ACC], y[m.Y_PITCH_ACC]) for y in out[1:] if y is not None]
    assert all(y is None for y in out[1 + len(acc):])       # nothing after its fault
    return np.array(acc).reshape(-1, 3), ref


def test_the_recorders_reference_gives_the_batch_twins_accelerations_tick_by_tick():
    config = preset_config("paper")
    road = scenario_road(config, 0.2)
    active = run(config, "sliding", road[None])
    passive, fault = run_passive(config, road[None], active.start)
    acc, ref = _reference(config, config, road)
    assert fault is None and ref.fault is None and acc.shape == (road.shape[0] - 1, 3)
    t = passive.traces
    np.testing.assert_allclose(acc, np.stack([t["heave_acc"][0], t["roll_acc"][0], t["pitch_acc"][0]], 1),
                               rtol=1e-12, atol=1e-12)
    assert ref.road_sample(1, road[1], DT) is None and ref.road_sample(road.shape[0], road[-1], DT) is None


def test_the_references_fault_ends_its_outputs_as_the_batch_twins_does():
    from support import BUMP_ROAD, PASSIVE_ONLY
    config, stiff = preset_config("paper", BUMP_ROAD), preset_config("paper", BUMP_ROAD + PASSIVE_ONLY)
    road = scenario_road(config, 1.0)
    active = run(config, "sliding", road[None])
    passive, fault = run_passive(stiff, road[None], active.start)
    acc, ref = _reference(config, stiff, road)
    assert ref.fault == fault and fault["t"] == pytest.approx(0.839)       # message and time
    assert acc.shape[0] == passive.traces["heave_acc"].shape[1] == round(0.839 / DT) - 1
    np.testing.assert_allclose(acc[:, 0], passive.traces["heave_acc"][0], rtol=1e-12, atol=1e-12)
