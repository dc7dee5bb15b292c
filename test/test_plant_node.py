"""The plant node's wiring in-process, without a graph: its inputs fed by hand, nothing spun
(what tick 0 waits for, swaps at a tick, its status; the gate's rules themselves are in
test_lockstep). Its own ROS domain, localhost discovery."""

import time

import numpy as np
import pytest

pytest.importorskip("rclpy")

from suspension_plant import model as m  # noqa: E402
from suspension_ros import topics as T  # noqa: E402
from suspension_ros.lockstep import Waiting  # noqa: E402

STANDBY_GRAPH = T.node_keys(True, [("adaptive", True)])


@pytest.fixture(scope="module")
def ros(ros_domain):
    import rclpy
    rclpy.init(args=[], domain_id=ros_domain())
    yield
    rclpy.try_shutdown()


def _plant(*params, graph=None):
    """A plant node on the paper preset with -p params, its road known for 10 ticks, the recorder
    and discovery taken as done."""
    from suspension_ros.nodes.plant import PlantNode
    graph = graph or T.node_keys()
    args = ["--ros-args", "-p", "graph:=[" + ", ".join(f"'{g}'" for g in graph) + "]", "-p", "duration:=0.01"]
    for p in params:
        args += ["-p", p]
    node = PlantNode(args=args, cli_args=args)
    for k in range(11):
        node.gate.road_sample(k, np.zeros(4), 0.0)
    node.gate.recorder_ack(10 ** 6, 0.0)
    node.ready = True
    return node


def _speak(node, j, k, flows):
    for i, flow in enumerate(flows):
        node.gate.command(j, i, k, flow, 0.0)
    node.advance()


def _waits_for_commands(node):
    verdict = node.gate.ready(time.monotonic())
    return isinstance(verdict, Waiting) and verdict.on == ("commands",)


@pytest.fixture
def plants(ros):
    made = []

    def make(*params, graph=None):
        made.append(_plant(*params, graph=graph))
        return made[-1]
    yield make
    for node in made:
        node.destroy_node()


def test_real_time_tick_0_waits_for_its_commands(plants):
    node = plants("realtime:=true")
    node.advance()
    assert node.gate.k == 0 and _waits_for_commands(node)    # no controller could have answered yet
    _speak(node, 0, 0, [1e-5] * 4)
    assert node.gate.k == 1 and node.selector.faults == []   # then paced: no false passive corner at t = 0


def test_a_scheduled_swap_at_0_waits_for_the_new_set_and_applies(plants):
    node = plants("swap_at:='0.0:adaptive'", graph=STANDBY_GRAPH)
    gates = {pub: subscribers for pub, _, subscribers in node.gated}
    assert gates[node.swap_pub[0]] == ("/metrics",)   # discovery waits for the recorder on /controller_swap
    node.advance()
    _speak(node, 0, 0, [1e-5] * 4)
    assert node.gate.k == 0 and _waits_for_commands(node)
    _speak(node, 1, 0, [2e-5] * 4)
    # tick 0 applied the new set's 2e-5, less the paper valve's dead zone (0.002 u_max, u_max = 1e-3)
    applied = node.run.plant.outputs[0, m.Y_VALVE_FLOW:m.Y_VALVE_FLOW + 4]
    assert node.gate.k == 1 and applied == pytest.approx([2e-5 - 2e-6] * 4, rel=1e-12)
    values = node.status()[2]
    assert [(s["from"], s["to"], s["tick"]) for s in values["swaps"]] == [("sliding", "adaptive", 0)]
    assert values["swap_refusals"] == [] and values["controller_set"] == "adaptive"


def test_a_refused_scheduled_swap_is_in_the_status(plants):
    # a standby not waited for until it speaks (one that never does), so the swap's tick can come
    node = plants("swap_at:='0.002:adaptive'", "standby_from_start:=false", graph=STANDBY_GRAPH)
    node.advance()
    for k in range(2):
        _speak(node, 0, k, [1e-5] * 4)
    _speak(node, 0, 2, [1e-5] * 4)                          # tick 2 does not wait for a set that never spoke
    values = node.status()[2]
    assert node.gate.k == 3 and values["swaps"] == [] and values["controller_set"] == "sliding"
    assert [(r["to"], r["tick"]) for r in values["swap_refusals"]] == [("adaptive", 2)]
    assert "has not sent a command" in values["swap_refusals"][0]["reason"]


def test_tick_0_waits_for_the_graphs_standby_unless_told_it_may_start_unconfigured(plants):
    node = plants(graph=STANDBY_GRAPH)
    node.advance()
    _speak(node, 0, 0, [1e-5] * 4)
    assert node.gate.k == 0 and _waits_for_commands(node)   # the standby's commands of tick 0 too
    _speak(node, 1, 0, [2e-5] * 4)
    assert node.gate.k == 1 and node.status()[2]["controller_set"] == "sliding"
    unconfigured = plants("standby_from_start:=false", graph=STANDBY_GRAPH)
    unconfigured.advance()
    _speak(unconfigured, 0, 0, [1e-5] * 4)                  # the standby never speaks
    assert unconfigured.gate.k == 1


def test_status_is_a_warning_while_a_fault_is_open_only(plants):
    node = plants()
    node.advance()
    _speak(node, 0, 0, [float("nan")] + [1e-5] * 3)
    level, message, values = node.status()
    assert node.gate.k == 1 and level == 1 and "fr invalid since t = 0.0000 s" in message
    _speak(node, 0, 1, [1e-5] * 4)
    level, message, values = node.status()
    assert level == 0 and "invalid" not in message and len(values["faults"]) == 1   # closed, still reported


def test_run_time_parameters_reach_the_gate_and_a_swap_applies_from_the_next_tick(plants):
    from rclpy.parameter import Parameter
    node = plants(graph=STANDBY_GRAPH)
    results = node.set_parameters([Parameter("command_timeout", value=2.0),
                                   Parameter("missing_ticks_passive", value=7)])
    assert all(r.successful for r in results)
    assert node.gate.command_timeout == 2.0 and node.selector.missing_ticks_passive == 7
    node.advance()
    _speak(node, 0, 0, [1e-5] * 4)
    _speak(node, 1, 0, [2e-5] * 4)
    (refused,) = node.set_parameters([Parameter("controller_set", value="skyhook")])
    assert not refused.successful and "no controller set 'skyhook'" in refused.reason
    (accepted,) = node.set_parameters([Parameter("controller_set", value="adaptive")])
    assert accepted.successful and node.gate.k == 1
    _speak(node, 0, 1, [1e-5] * 4)
    assert node.gate.k == 1 and _waits_for_commands(node)    # the swap tick waits for the new set
    _speak(node, 1, 1, [2e-5] * 4)
    values = node.status()[2]
    assert node.gate.k == 2 and values["controller_set"] == "adaptive"
    assert [(s["from"], s["to"], s["tick"]) for s in values["swaps"]] == [("sliding", "adaptive", 1)]
