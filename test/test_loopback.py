"""With localhost discovery (the default) every socket of every node of the graph is bound to
127.0.0.1: what it listens on for discovery and data, and what it sends from (`graph_env` gives
the nodes `launch.LOOPBACK_PROFILE`). The sockets are read from /proc while the nodes run, and the
run still discovers every node and gives the batch simulator's numbers. A command's own
participant (the launcher's probe, swap, standby, replay) takes the same profile; where it
applies is decided by `launch.localhost_discovery`, tested on its own."""

import math
import os
import subprocess
import sys
import time

import pytest

pytest.importorskip("rclpy")

from test_graph_run import _batch, _graph_run  # noqa: E402

from support import descendants, open_files, sockets  # noqa: E402
from suspension_ros.launch import LOOPBACK_PROFILE, localhost_discovery  # noqa: E402

DURATION = 0.8   # past the metrics' 0.5 s warm-up


def _node_sockets():
    """{(pid, argv): [(kind, address)]} of this process's node processes, with the shared memory
    files each has open."""
    found = {}
    for pid, argv in descendants(os.getpid()).items():
        if any(a.startswith("suspension_ros.") for a in argv):
            shm = open_files(pid)
            found[(pid, " ".join(argv))] = sockets(pid) + [("shm", p) for p in shm if p.startswith("/dev/shm/fastrtps")]
    return found


def _assert_loopback(where, socks):
    inet = [(kind, address) for kind, address in socks if kind in ("udp", "udp6", "tcp", "tcp6")]
    assert inet, where   # the check sees the process's sockets at all
    assert all(kind == "udp" and address.startswith("127.0.0.1:") for kind, address in inet), (where, inet)
    assert not [s for s in socks if s[0] in ("raw", "raw6", "packet")], (where, socks)


def test_every_node_socket_is_on_loopback_and_the_run_equals_batch(tmp_path_factory, ros_domain):
    seen = {}

    def progress(acked_ns):
        # at the recorder's first ack every node has its participant, and none has left yet
        if acked_ns is not None and not seen:
            seen.update(_node_sockets())

    graph = _graph_run(tmp_path_factory, ros_domain(), False, duration=DURATION, progress=progress)
    assert len(seen) == len(graph["launched"]["nodes"]) == 8, sorted(seen)
    for (pid, argv), socks in seen.items():
        _assert_loopback(argv, socks)
        assert any(kind == "shm" for kind, _ in socks), (argv, socks)   # data by shared memory
    report = graph["report"]
    for name, entry in report["topics"].items():
        assert entry["expected"] == entry["recorded"], (name, entry)
    _, expected = _batch(DURATION)
    assert math.isclose(report["Jc"], expected["Jc"], rel_tol=1e-9)
    assert math.isclose(report["Ja"], expected["Ja"], rel_tol=1e-9)
    assert report["faults"] == []


def test_a_command_s_own_participant_is_on_loopback(ros_domain):
    """`swap` on a domain where no graph runs: its client's participant waits for a plant; every
    socket it opened is on 127.0.0.1 (the sockets are opened when the participant is made)."""
    env = {k: v for k, v in os.environ.items() if k != "FASTRTPS_DEFAULT_PROFILES_FILE"}
    command = subprocess.Popen([sys.executable, "-m", "suspension_sil", "swap", "--to", "adaptive",
                                "--domain-id", str(ros_domain()), "--timeout", "60"], env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        last, steady_since = None, None
        end = time.monotonic() + 60.0
        while time.monotonic() < end and command.poll() is None:
            now = sorted(s for s in sockets(command.pid) if s[0].startswith(("udp", "tcp")))
            steady_since = steady_since if now and now == last else time.monotonic()
            if time.monotonic() - steady_since > 1.0:
                break
            last = now
            time.sleep(0.1)
        socks = sockets(command.pid)
    finally:
        command.kill()
        command.wait()
    _assert_loopback("swap", socks)


@pytest.mark.parametrize("given, expected", [
    ({}, {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT", "FASTRTPS_DEFAULT_PROFILES_FILE": LOOPBACK_PROFILE}),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
     {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT", "FASTRTPS_DEFAULT_PROFILES_FILE": LOOPBACK_PROFILE}),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}, {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}),
    ({"ROS_STATIC_PEERS": "10.0.0.2"}, {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_STATIC_PEERS": "10.0.0.2"}),
    ({"FASTRTPS_DEFAULT_PROFILES_FILE": "mine.xml"},
     {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "FASTRTPS_DEFAULT_PROFILES_FILE": "mine.xml"}),
])
def test_the_loopback_profile_only_where_discovery_is_localhost_and_the_user_gave_no_profile(
        given, expected, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)   # no DEFAULT_FASTRTPS_PROFILES.xml here
    env = dict(given)
    localhost_discovery(env)
    assert env == expected
