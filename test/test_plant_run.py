"""The plant's run tick by tick (suspension_ros.plant_run) without ROS: what happens in which order,
that tick k steps with the commands of tick k and road sample k+1, the passive twin following
/clock, and what a long wait says."""

import numpy as np
import pytest

from support import preset_config
from suspension_controller.closed_loop import closed_loop_equilibrium
from suspension_plant import parameters as P
from suspension_plant.plant import Plant
from suspension_ros.command_selector import CLOSED, CommandSelector
from suspension_ros.lockstep import Lockstep
from suspension_ros.plant_run import FINISHED, Applied, Outputs, PlantRun, ReferenceLost

DT, SUBSTEPS = 1e-3, 3
ROAD = np.array([[0.0, 0.0, 0.0, 0.0], [1e-3, 0.0, -1e-3, 2e-3], [2e-3, 1e-3, 0.0, 0.0], [0.0, 3e-3, 1e-3, 0.0]])
FLOWS = [(1e-4, -2e-4, 3e-4, 0.0), (-1e-4, 5e-5, 0.0, 2e-4)]


@pytest.fixture(scope="module")
def config():
    return preset_config("paper")


def _run(config, n=2, selector=True, **options):
    sel = CommandSelector(["sliding"], "sliding", DT, config.shared["valve.max_flow"]) if selector else None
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


def test_the_passive_twin_steps_with_closed_valves_once_the_clock_is_there(config):
    run = _run(config, n=1, selector=False)
    run.gate.road_sample(0, ROAD[0], 0.0)
    run.gate.road_sample(1, ROAD[1], 0.0)
    assert _events(run) == [Outputs(())]
    run.gate.clock_at(1)
    assert _events(run) == [Applied(CLOSED), Outputs(()), FINISHED]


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


def test_the_references_fault_ends_its_outputs_not_its_run_and_the_active_cars_fault_propagates():
    from support import BUMP_ROAD, PASSIVE_ONLY
    from suspension_config.scenario import scenario_road
    from suspension_plant.plant import PlantFault
    config = preset_config("paper", BUMP_ROAD + PASSIVE_ONLY)
    road = scenario_road(config, 1.0)
    n = road.shape[0] - 1
    for reference in (True, False):
        run = PlantRun(config, "sliding", config.nodes["plant"]["substeps"], Lockstep(n, DT, None), reference)
        for k, heights in enumerate(road):
            run.gate.road_sample(k, heights, 0.0)
        run.gate.clock_at(n)
        if not reference:
            with pytest.raises(PlantFault, match="not finite"):
                _events(run)
            continue
        events = _events(run)
        lost = [i for i, e in enumerate(events) if isinstance(e, ReferenceLost)]
        assert len(lost) == 1 and events[-1] == FINISHED and run.gate.k == n     # the run goes on to its end
        assert run.fault["t"] == pytest.approx(0.839) and run.status(0.0)["plant_fault"] == run.fault
        # tick 0's outputs and those of the 838 steps before the one that fails (to t = 0.839 s)
        assert sum(isinstance(e, Outputs) for e in events[:lost[0]]) == round(0.839 / DT)
        assert not any(isinstance(e, Outputs) for e in events[lost[0]:])         # and says nothing more
