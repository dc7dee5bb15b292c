"""No silent mixing: a run refuses a domain where a stray node publishes on its topics, and a
second publisher of a valve command that appears while the run goes fails it at once, naming both
nodes. Without --domain-id a run takes a domain where no participant is."""

import os
import socket
import subprocess
import sys

import pytest

import support
from support import Probe
from suspension_ros.launch import FREE_DOMAINS, free_domain

STRAY = """
import rclpy, sys
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node("stray")
pub = node.create_publisher(JointState, sys.argv[1], QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
node.create_timer(0.01, lambda: pub.publish(JointState(name=["valve"], velocity=[1e-4])))
print("up", flush=True)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""


def _stray(domain, topic):
    return subprocess.Popen([sys.executable, "-c", STRAY, topic], env=dict(os.environ, ROS_DOMAIN_ID=str(domain)),
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)


def _run(domain, out, duration):
    return subprocess.Popen([sys.executable, "-m", "suspension_sil", "run", "--duration", str(duration), "--out",
                             str(out), "--domain-id", str(domain), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_a_stray_publisher_in_the_domain_is_refused_before_the_start(ros_domain, tmp_path):
    domain = ros_domain()
    stray = _stray(domain, "/fr/valve_command")
    try:
        assert stray.stdout.readline() == "up\n"
        proc = _run(domain, tmp_path, 1.0)
        _, err = proc.communicate(timeout=120)
    finally:
        stray.terminate()
        stray.wait(timeout=10)
    assert proc.returncode == 1
    assert "/fr/valve_command published by /stray" in err
    # no node of the graph joined the domain: its processes, held before ROS while the launcher
    # looked, ended on its refusal without a word (a controller that starts logs "active: ...")
    logs = {f.name: f.read_text() for f in (tmp_path / "logs").glob("*.log")}
    assert "fr_strut_controller.log" in logs and set(logs.values()) == {""}, logs


def test_a_second_publisher_of_a_valve_command_fails_the_run_naming_both(ros_domain, tmp_path):
    domain = ros_domain()
    proc = _run(domain, tmp_path, 30.0)
    try:
        with Probe(domain) as probe:   # the graph is up, every node of it, once lockstep runs
            probe.wait_sim(0.01, timeout=120, proc=proc)
        stray = _stray(domain, "/fl/valve_command")
        try:
            _, err = proc.communicate(timeout=60)
        finally:
            stray.terminate()
            stray.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    assert "/fl/valve_command is published by /fl/strut_controller and /stray" in err


def test_a_domain_with_a_participant_is_not_free():
    d = free_domain(start=40)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("", 7410 + 250 * d + 2 * 3))  # participant 3 of domain d
        assert free_domain(start=d - 1) != d
    assert free_domain(start=d - 1) == d


def test_a_domain_with_a_ros_node_is_not_free(ros_domain):
    d = ros_domain()
    if free_domain(start=d - 1) != d:
        pytest.skip(f"domain {d} is taken by someone else already")
    stray = _stray(d, "/elsewhere")
    try:
        assert stray.stdout.readline() == "up\n"
        assert free_domain(start=d - 1) != d
    finally:
        stray.terminate()
        stray.wait(timeout=10)


def test_two_test_sessions_on_one_machine_never_share_a_ros_domain():
    """A second session (a process of its own) whose next id is a domain this one holds takes
    another."""
    held = support.domain()
    child = subprocess.run([sys.executable, "-c", "import itertools, support\n"
                            f"support._domains = itertools.count({held - 1})\nprint(support.domain())"],
                           env={**os.environ, "PYTHONPATH": os.path.dirname(support.__file__)},
                           capture_output=True, text=True, timeout=60)
    assert child.returncode == 0, child.stderr
    assert int(child.stdout) != held and 1 <= int(child.stdout) <= FREE_DOMAINS
