"""A user's controller node in place of a built-in one: the example strut controller
(examples/strut_controller.py, u = 0) at /fr as an external process, multi-process and composed,
and the example body controller (examples/body_controller.py) at /body_controller.

Independent expectation: the plant applies exactly the flow commanded, so /fr's applied valve flow
is 0 at every tick while the other corners, run by the sliding law, move their valves; the run
repeated, and the composed run, are bit-identical (lockstep, one road). The example body law
requests each strut's static force: every request in the bag is the plant's static force of its
corner, and the strut controllers follow it at every tick."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from support import Probe, processes_mentioning
from suspension_bag import read_messages
from suspension_ros import topics as T
from suspension_ros.launch import EXTERNAL_PROFILE

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
EXAMPLE = EXAMPLES / "strut_controller.py"
DURATION = 1.0
TICKS = 1001
#: what the launcher says the external strut controller must do
STRUT_CONTRACT = ("subscribe /fr/strut_state (sensor_msgs/msg/JointState)", "publish   /fr/valve_command")


def _run(tmp_path, domain, *more, duration=DURATION, during=None, example=EXAMPLE, fqn="/fr/strut_controller",
         contract=STRUT_CONTRACT):
    # the profile the launcher names: a dead node leaves the graph within about 2 s
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), FASTRTPS_DEFAULT_PROFILES_FILE=EXTERNAL_PROFILE)
    # the user's node starts first here; it waits for the plant as it would in any order
    ns, _, name = fqn.rpartition("/")
    node = subprocess.Popen([sys.executable, str(example), "--ros-args", "-r", f"__node:={name}",
                             "-r", f"__ns:={ns or '/'}"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        run = subprocess.Popen([sys.executable, "-m", "suspension_sil", "run", "--duration", str(duration),
                                "--out", str(tmp_path), "--domain-id", str(domain), "--external",
                                fqn, "--json", "--quiet", *more],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if during:
            during(node, domain)
        out, err = run.communicate(timeout=300)
    finally:
        node.kill()
        node.wait(timeout=10)
        if run.poll() is None:
            run.kill()
    proc = subprocess.CompletedProcess(run.args, run.returncode, out, err)
    assert proc.returncode == 0, proc.stderr
    assert f"waiting for the external node {fqn}" in proc.stderr
    assert all(line in proc.stderr for line in contract), proc.stderr
    assert f"FASTRTPS_DEFAULT_PROFILES_FILE={EXTERNAL_PROFILE}" in proc.stderr
    return json.loads(proc.stdout), tmp_path / "run.mcap"


def _plant_values(bag):
    # repr gives every float exactly (NaN too, which == would not); the CDR bytes themselves may
    # differ in their padding between the composed process and the multi-process graph
    return [(m.topic, repr(m.message)) for m in read_messages(bag, ["/plant/corners", "/body/odom", "/fr/strut_state"])]


@pytest.fixture(scope="module")
def runs(ros_domain, tmp_path_factory):
    return {name: _run(tmp_path_factory.mktemp(name), ros_domain(), *more)
            for name, more in [("first", ()), ("again", ()), ("composed", ("--composed",))]}


def test_the_external_corner_applies_the_example_law(runs):
    report, bag = runs["first"]
    assert report["external"] == ["/fr/strut_controller"]
    assert "/fr/strut_controller" in report["nodes"]
    assert report["faults"] == []
    for topic, v in report["topics"].items():
        assert v["expected"] is None or v["recorded"] == v["expected"], topic
    flows = [list(m.message.velocity) for m in read_messages(bag, ["/plant/corners"])]
    assert len(flows) == TICKS
    assert all(f[0] == 0.0 for f in flows)
    for i in (1, 2, 3):  # the sliding law moves the valves of the other corners
        assert max(abs(f[i]) for f in flows) > 1e-7
    commands = [m.message for m in read_messages(bag, ["/fr/valve_command"])]
    assert [c.header.stamp.sec * 10**9 + c.header.stamp.nanosec for c in commands] == \
        [k * 1_000_000 for k in range(TICKS)]  # exactly one per tick, stamped with its tick


def test_repeated_and_composed_runs_are_bit_identical(runs):
    first = _plant_values(runs["first"][1])
    assert len(first) == 3 * TICKS
    assert _plant_values(runs["again"][1]) == first
    assert _plant_values(runs["composed"][1]) == first
    assert runs["composed"][0]["external"] == ["/fr/strut_controller"]


def _kill_when_running(node, domain):
    with Probe(domain) as probe:   # lockstep runs once every node is up: some hundred ticks in
        probe.wait_sim(0.3, timeout=200)
    node.send_signal(signal.SIGKILL)


def test_an_external_node_that_dies_is_a_fault_like_a_killed_built_in_one(ros_domain, tmp_path):
    report, bag = _run(tmp_path, ros_domain(), duration=3.0, during=_kill_when_running)
    fr = [f for f in report["faults"] if f["corner"] == "fr"]
    assert [f["kind"] for f in fr] == ["held", "passive"], report["faults"]
    held, passive = fr  # held for missing_ticks_passive (5) ticks, then passive to the end
    assert 0.0 < held["start"] and held["end"] == pytest.approx(held["start"] + 4e-3)
    assert passive["start"] == pytest.approx(held["end"] + 1e-3) and passive["end"] == pytest.approx(2.999)
    assert [(e["node"], e["event"], e["reason"]) for e in report["lost_nodes"]] == \
        [("/fr/strut_controller", "left", "left the ROS graph")]
    assert [f for f in report["faults"] if f["corner"] != "fr"] == []


def test_no_process_is_left(runs):
    assert not processes_mentioning(str(runs["first"][1].parent))


def test_the_example_body_controller_runs_external_and_the_struts_follow_it(ros_domain, tmp_path):
    # 0.3 s of sim time (a warm-up of 0.1 s leaves the metrics samples): the suite is long already
    report, bag = _run(tmp_path, ros_domain(), "--set", "metrics.warmup=0.1", duration=0.3,
                       example=EXAMPLES / "body_controller.py", fqn="/body_controller",
                       contract=("subscribe /body/odom (nav_msgs/msg/Odometry)", "publish   /fr/requested_force"))
    n = 300
    assert report["external"] == ["/body_controller"] and report["faults"] == [] and report["lost_nodes"] == []
    for topic, v in report["topics"].items():
        assert v["expected"] is None or v["recorded"] == v["expected"], topic
    statuses = {}
    for m in read_messages(bag, [T.DIAGNOSTICS]):
        for st in m.message.status:
            statuses[st.name] = T.diagnostic_status(st)[2]
    static = statuses["/plant"]["static_force"]    # the plant's, from its equilibrium
    for i, c in enumerate(T.CORNERS):
        requests = [(T.stamp_tick(m.message.header.stamp, 1_000_000), m.message.effort[0], m.message.velocity[0])
                    for m in read_messages(bag, [T.corner_topic(c, T.REQUESTED_FORCE)])]
        assert [k for k, _, _ in requests] == list(range(n + 1)), c      # one per tick, stamped with it
        assert all(f == pytest.approx(static[i], rel=1e-9) and rate == 0.0 for _, f, rate in requests), c
        strut = statuses[f"/{c}/strut_controller"]
        assert strut["finished"] and not strut["body_lost"] and strut["static_force_ticks"] == 0, strut
        assert strut["request_tick"] == n, strut     # lockstep: its last tick waited for the request

