"""Controller sets on a running graph: a hot-standby adaptive set, a swap at one tick boundary
(lockstep), bumpless, recorded and reported, and a refused one reported. One 1 s multi-process run
shared by the graph tests; the `swap` command's logic and the CLI's checks without a graph."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")

from support import Probe, descendants, in_thread, preset_config  # noqa: E402
from support import joined as joined_box  # noqa: E402
from suspension_bag import read_messages  # noqa: E402
from suspension_config.scenario import scenario_road  # noqa: E402
from suspension_ros import topics as T  # noqa: E402
from suspension_ros.launch import graph_plan, launch  # noqa: E402
from suspension_sil.report import build_report  # noqa: E402
from suspension_sil.simulate import run  # noqa: E402

DURATION, DT, SWAP_AT, REFUSED_AT = 1.0, 1e-3, 0.6, 0.9
SWAP_TICK = int(round(SWAP_AT / DT))


def _config():
    # no dead zone, a rough road: the applied flow is the command, and the laws differ visibly
    return preset_config("paper", ["road_generator.kind=paper", "road_generator.power=1", "road_generator.seed=1",
                                   "valve.dead_zone_left=0", "valve.dead_zone_right=0"])


@pytest.fixture(scope="module")
def swapped(tmp_path_factory, ros_domain):
    out = tmp_path_factory.mktemp("swap")
    config = _config()
    (out / "params.yaml").write_text(config.to_ros_yaml())
    plan = graph_plan("sliding", DURATION, out / "params.yaml", out / "run.mcap", standby=["adaptive"],
                      swap_at=[(SWAP_AT, "adaptive"), (REFUSED_AT, "adaptive")])
    launched = launch(plan, str(out), ros_domain(), timeout=180)
    report = build_report(out / "run.mcap", config, "sliding", "lockstep", launched["nodes"], DURATION)
    commands = {}
    for prefix in ("", "/adaptive"):
        for c in T.CORNERS:
            topic = prefix + T.corner_topic(c, T.VALVE_COMMAND)
            commands[topic] = {T.stamp_tick(m.message.header.stamp, int(DT * 1e9)): m.message.velocity[0]
                               for m in read_messages(out / "run.mcap", [topic])}
    return {"out": out, "config": config, "launched": launched, "report": report, "commands": commands}


def test_both_sets_run_and_every_process_ends(swapped):
    nodes = swapped["launched"]["nodes"]
    assert "/adaptive/body_controller" in nodes and "/adaptive/rr/strut_controller" in nodes
    assert not swapped["launched"]["dead"]
    for entry in swapped["report"]["topics"].values():
        assert entry["expected"] == entry["recorded"], entry
    n = int(round(DURATION / DT))
    assert all(len(c) == n + 1 for c in swapped["commands"].values())  # the standby computed every tick


def test_swap_is_reported_and_recorded(swapped):
    report = swapped["report"]
    assert report["swaps"] == [{"t": pytest.approx(SWAP_AT), "from": "sliding", "to": "adaptive"}]
    assert report["swap_gaps_s"] == [0.0] and report["faults"] == []
    assert report["swap_refusals"] == [{"t": pytest.approx(REFUSED_AT), "tick": round(REFUSED_AT / DT),
                                        "to": "adaptive", "reason": "controller set 'adaptive' is selected already"}]
    first, second = report["segments"]
    assert (first["controller"], second["controller"]) == ("sliding", "adaptive")
    assert first["end"] == second["start"] == pytest.approx(SWAP_AT) and second["end"] == pytest.approx(DURATION)
    assert 0 < first["Jc"] and 0 < second["Jc"] and "rms_body_acc_m_s2" in second["metrics"]


def test_each_tick_applies_one_set_and_the_swap_tick_is_the_new_sets(swapped):
    applied = swapped["report"]["traces"]["valve_flow"]     # tick k + 1: the flow applied over [t_k, t_k+1]
    n = int(round(DURATION / DT))
    for i, c in enumerate(T.CORNERS):
        old = swapped["commands"][T.corner_topic(c, T.VALVE_COMMAND)]
        new = swapped["commands"]["/adaptive" + T.corner_topic(c, T.VALVE_COMMAND)]
        assert any(old[k] != new[k] for k in range(SWAP_TICK, n))   # the two laws do differ
        for k in range(n):
            expected = old[k] if k < SWAP_TICK else new[k]
            assert applied[k + 1, i] == pytest.approx(expected, rel=1e-12, abs=0.0), (c, k)


def test_selected_set_before_the_swap_equals_the_batch_run(swapped):
    config = swapped["config"]
    batch = run(config, "sliding", scenario_road(config, DURATION)[None])
    got = swapped["report"]["traces"]["heave_acc"][1:SWAP_TICK + 1]
    want = batch.traces["heave_acc"][0][:SWAP_TICK]
    assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want)))


def test_swap_is_bumpless(swapped):
    """The strut force change across the swap tick is within the normal tick-to-tick change."""
    force = swapped["report"]["traces"]["strut_force"]
    change = np.abs(np.diff(force, axis=0))           # change[k]: from tick k to k + 1
    steady = change[int(0.5 / DT):SWAP_TICK - 1]      # after the warm-up, before the swap
    across = change[SWAP_TICK:SWAP_TICK + 2]          # the first two ticks driven by the new set
    assert np.all(across <= steady.max(axis=0)), (across, steady.max(axis=0))


# ---------------------------------------------------------------- a set that joins while the graph runs

JOIN_DURATION = 4.0


def _cli(*args):
    return subprocess.Popen([sys.executable, "-m", "suspension_sil", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _node_pid(module):
    return next(pid for pid, argv in descendants(os.getpid()).items() if f"suspension_ros.nodes.{module}" in argv)


def _held(pid, ready, limit=12.0):
    """Stop node `pid` until `ready()` (or `limit` s): lockstep waits for a stopped node, so the run
    holds still while a command starts (seconds on a busy machine) whatever the machine's speed;
    for less than Fast DDS's default participant lease (20 s), after which the stopped node would be
    rediscovered as a new publisher."""
    os.kill(pid, signal.SIGSTOP)
    try:
        end = time.monotonic() + limit
        while not ready() and time.monotonic() < end:
            time.sleep(0.05)
    finally:
        os.kill(pid, signal.SIGCONT)


@pytest.fixture(scope="module")
def joined(tmp_path_factory, ros_domain):
    """A 4 s lockstep run of the sliding set alone; while it runs `standby start adaptive` starts
    an adaptive set, `swap --to adaptive` selects it once it keeps up, `swap --to sliding --retire`
    swaps back and deactivates the adaptive set's nodes. The run holds still while each command
    starts, so that every step happens early in the run on a busy machine too."""
    out = tmp_path_factory.mktemp("joined")
    config = _config()
    (out / "params.yaml").write_text(config.to_ros_yaml())
    plan = graph_plan("sliding", JOIN_DURATION, out / "params.yaml", out / "run.mcap")
    domain = ros_domain()
    with Probe(domain) as probe:
        def swap_listeners():
            return {bytes(e.endpoint_gid) for e in probe.node.get_subscriptions_info_by_topic(T.CONTROLLER_SWAP)
                    if e.node_name == "swap_client"}

        def swapped(*args):
            """Run `swap`, the run held until the command listens for the plant's swap events."""
            before = swap_listeners()
            command = _cli("swap", *args, "--domain-id", str(domain), "--timeout", "60", "--json")
            _held(_node_pid("road_generator"), lambda: swap_listeners() - before)
            out, err = command.communicate(timeout=120)
            return subprocess.CompletedProcess(command.args, command.returncode, out, err)

        def join_and_swap():
            probe.wait_sim(0.6)   # past the metrics' warm-up: the first stretch has its own numbers
            standby = _cli("standby", "start", "adaptive", "--domain-id", str(domain))
            try:
                topic = T.set_topic("adaptive", "rr", T.VALVE_COMMAND)
                _held(_node_pid("road_generator"), lambda: probe.node.count_subscribers(topic) >= 2)
                probe.wait_sim(0.7)   # the set runs in standby before it is swapped to
                there = swapped("--to", "adaptive")
                back = swapped("--to", "sliding", "--retire")
                _, err = standby.communicate(timeout=120)
            finally:
                if standby.poll() is None:
                    standby.kill()
            return there, back, standby.returncode, err

        box = in_thread(join_and_swap)
        launched = launch(plan, str(out), domain, timeout=240)
        there, back, standby_code, standby_err = joined_box(box, timeout=240)
    report = build_report(out / "run.mcap", config, "sliding", "lockstep", launched["nodes"], JOIN_DURATION)
    commands = {}
    for topic in [T.corner_topic(c, T.VALVE_COMMAND) for c in T.CORNERS] + \
            [T.set_topic("adaptive", c, T.VALVE_COMMAND) for c in T.CORNERS]:
        commands[topic] = {T.stamp_tick(m.message.header.stamp, int(DT * 1e9)): m.message.velocity[0]
                           for m in read_messages(out / "run.mcap", [topic])}
    return {"config": config, "report": report, "there": there, "back": back, "standby": (standby_code, standby_err),
            "commands": commands, "launched": launched}


def test_a_set_started_while_the_graph_runs_is_swapped_to_and_back(joined):
    there, back = joined["there"], joined["back"]
    assert there.returncode == 0, there.stderr
    assert back.returncode == 0, back.stderr
    code, err = joined["standby"]
    assert code == 0 and "controller set adaptive (adaptive): 5 nodes under /adaptive" in err, err
    report = joined["report"]
    swaps = report["swaps"]
    assert [(s["from"], s["to"]) for s in swaps] == [("sliding", "adaptive"), ("adaptive", "sliding")], swaps
    assert 0 < swaps[0]["t"] < swaps[1]["t"] < JOIN_DURATION
    assert report["faults"] == [] and not joined["launched"]["dead"]
    assert [s["controller"] for s in report["segments"]] == ["sliding", "adaptive", "sliding"]
    # retired (struts first) while the run goes on: each one lost, no longer waited for, and the run
    # went to its end (the run may end before the last of them is retired)
    retired = {(node, "inactive", "lifecycle: deactivating (no longer active)")
               for node in T.set_node_names("/adaptive", True)}
    lost = [(e["node"], e["event"], e["reason"]) for e in report["lost_nodes"]]
    assert lost and set(lost) <= retired, lost


def test_each_tick_applies_the_set_selected_then(joined):
    applied = joined["report"]["traces"]["valve_flow"]     # tick k + 1: the flow applied over [t_k, t_k+1]
    a, b = (round(s["t"] / DT) for s in joined["report"]["swaps"])
    n = int(round(JOIN_DURATION / DT))
    for i, c in enumerate(T.CORNERS):
        old, new = (joined["commands"][t] for t in (T.corner_topic(c, T.VALVE_COMMAND),
                                                     T.set_topic("adaptive", c, T.VALVE_COMMAND)))
        assert min(new) < a and all(k in new for k in range(a, b))   # recorded, from before the swap on
        for k in range(n):
            expected = new[k] if a <= k < b else old[k]
            assert applied[k + 1, i] == pytest.approx(expected, rel=1e-12, abs=0.0), (c, k)


def test_before_the_set_joined_and_swapped_the_run_is_the_batch_run(joined):
    config = joined["config"]
    a = round(joined["report"]["swaps"][0]["t"] / DT)
    batch = run(config, "sliding", scenario_road(config, JOIN_DURATION)[None])
    got = joined["report"]["traces"]["heave_acc"][1:a + 1]
    want = batch.traces["heave_acc"][0][:a]
    assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want)))


class FakeClient:
    """The plant side of `swap` as a scripted double: a graph whose scheduled swap has selected
    the adaptive set already (the plant's controller_set parameter still says '')."""

    def __init__(self):
        self.events, self.calls = [], []
        self.executor = self

    def spin_once(self, timeout_sec=0.0):
        pass

    def parameter(self, node, name, timeout):
        return {"graph": T.node_keys(True, [("adaptive", True)]), "controller": "sliding",
                "controller_set": ""}[name]

    def nodes(self):
        return ["/plant", "/fr/strut_controller"]

    def lifecycle(self, node, timeout):
        return "active"

    def follow_swaps(self, timeout):
        self.calls.append("follow")

    def set_parameter(self, node, name, value, timeout):
        from rcl_interfaces.msg import SetParametersResult
        self.calls.append(("set", value))
        self.events.append({"t": 0.8, "from": "adaptive", "to": value, "tick": 800, "gap_s": 0.0})
        return SetParametersResult(successful=True)

    def transition(self, node, transition_id, timeout):
        self.calls.append(("transition", node, transition_id))


def test_swap_retires_the_set_the_plant_applied_before_and_listens_before_it_asks():
    from lifecycle_msgs.msg import Transition

    from suspension_sil.commands.swap import swap
    client = FakeClient()
    event = swap(client, "sliding", True, 5.0)
    assert event["from"] == "adaptive"
    assert client.calls.index("follow") < client.calls.index(("set", "sliding"))
    retired = [c[1] for c in client.calls if c[0] == "transition"]
    assert retired == ["/adaptive/rr/strut_controller", "/adaptive/rl/strut_controller",
                       "/adaptive/fl/strut_controller", "/adaptive/fr/strut_controller", "/adaptive/body_controller"]
    assert {c[2] for c in client.calls if c[0] == "transition"} == {Transition.TRANSITION_DEACTIVATE}


@pytest.mark.parametrize("args, message", [
    (["--swap-at", "inf:adaptive"], "swap 'inf:adaptive': expected T:SET with a finite T >= 0"),
    (["--swap-at", "1.0:adaptive"], "swap 1:adaptive: T must be before the end of the run (1 s)"),
    (["--swap-at", "0.5:adaptive", "--swap-at", "0.5:skyhook"], "one swap per tick"),
])
def test_run_refuses_a_swap_that_cannot_apply_before_starting_anything(tmp_path, capsys, args, message):
    from suspension_sil.cli import main as cli
    try:
        code = cli(["run", "--duration", "1", "--out", str(tmp_path / "o"), *args])
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    assert code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "o" / "logs").exists()
