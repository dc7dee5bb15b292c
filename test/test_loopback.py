"""With localhost discovery (the default) every socket of every node of the graph is bound to
127.0.0.1: what it listens on for discovery and data, and what it sends from (`graph_env` gives
the nodes `launch.LOOPBACK_PROFILE`). The sockets are read from /proc while the nodes run, and the
run still discovers every node and gives the batch simulator's numbers."""

import math
import os

import pytest

pytest.importorskip("rclpy")

from test_graph_run import _batch, _graph_run  # noqa: E402

from support import descendants, sockets  # noqa: E402

DURATION = 0.8   # past the metrics' 0.5 s warm-up


def _node_sockets():
    """{(pid, argv): [(kind, address)]} of this process's node processes, with the shared memory
    files each has open."""
    found = {}
    for pid, argv in descendants(os.getpid()).items():
        if any(a.startswith("suspension_ros.") for a in argv):
            shm = [os.readlink(f"/proc/{pid}/fd/{fd}") for fd in os.listdir(f"/proc/{pid}/fd")]
            found[(pid, " ".join(argv))] = sockets(pid) + [("shm", p) for p in shm if p.startswith("/dev/shm/fastrtps")]
    return found


def test_every_node_socket_is_on_loopback_and_the_run_equals_batch(tmp_path_factory, ros_domain):
    seen = {}

    def progress(acked_ns):
        # at the recorder's first ack every node has its participant, and none has left yet
        if acked_ns is not None and not seen:
            seen.update(_node_sockets())

    graph = _graph_run(tmp_path_factory, ros_domain(), False, duration=DURATION, progress=progress)
    assert len(seen) == len(graph["launched"]["nodes"]) == 9, sorted(seen)
    for (pid, argv), socks in seen.items():
        inet = [(kind, address) for kind, address in socks if kind in ("udp", "udp6", "tcp", "tcp6")]
        assert inet, argv   # the check sees the node's sockets at all
        assert all(kind == "udp" and address.startswith("127.0.0.1:") for kind, address in inet), (argv, inet)
        assert not [s for s in socks if s[0] in ("raw", "raw6", "packet")], (argv, socks)
        assert any(kind == "shm" for kind, _ in socks), (argv, socks)   # data by shared memory
    report = graph["report"]
    for name, entry in report["topics"].items():
        assert entry["expected"] == entry["recorded"], (name, entry)
    _, expected = _batch(DURATION)
    assert math.isclose(report["Jc"], expected["Jc"], rel_tol=1e-9)
    assert math.isclose(report["Ja"], expected["Ja"], rel_tol=1e-9)
    assert report["faults"] == []
