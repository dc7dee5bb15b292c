"""The launcher's stop: a child that ignores SIGINT and SIGTERM is killed and named, its stacks in
its log, one that stops on SIGINT is not (a stop that hangs cannot hide behind the SIGKILL); a
held node process starts on the launcher's go only."""

import subprocess
import sys

from suspension_ros.launch import stop_all

CHILD = """
import signal, sys, time
from suspension_ros.launch import stacks_on_signal
stacks_on_signal()
if sys.argv[1] == "stubborn":
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
else:
    signal.signal(signal.SIGINT, lambda *_: sys.exit(0))
print("up", flush=True)
def hanging_here():
    time.sleep(120)
hanging_here()
"""


def test_a_child_that_ignores_sigint_and_sigterm_is_killed_and_named(tmp_path):
    procs = {}
    for name in ("/stubborn", "/polite"):
        log = open(tmp_path / f"{name[1:]}.log", "w")
        procs[name] = (subprocess.Popen([sys.executable, "-c", CHILD, name[1:]], stdout=subprocess.PIPE,
                                        stderr=log, text=True), log)
    for p, _ in procs.values():
        assert p.stdout.readline() == "up\n"   # its handlers are in place
    lines = []
    stop_all(procs, grace=0.5, echo=lines.append)
    assert procs["/stubborn"][0].returncode == -9 and procs["/polite"][0].returncode == 0
    for p, _ in procs.values():
        p.stdout.close()
    assert len(lines) == 1 and "/stubborn" in lines[0] and "/polite" not in lines[0] and "killed" in lines[0], lines
    assert "in hanging_here" in (tmp_path / "stubborn.log").read_text()   # where it hung
    assert (tmp_path / "polite.log").read_text() == ""



HELD = """
import sys
from suspension_ros.node_base import held_start
from suspension_ros.nodes.{module} import {cls}
held_start([{cls}])
print("released", "scipy.optimize" in sys.modules, flush=True)
"""


def test_a_held_node_process_starts_on_go_only_and_ends_on_anything_else():
    """What the launcher starts (HELD_START) waits for its `go` on stdin before ROS, having
    imported scipy.optimize only for a node that uses the rest state; EOF or another line (the
    launcher gave up) end it, code 0, without starting."""
    import os

    from suspension_ros.node_base import HELD_START
    env = dict(os.environ, **{HELD_START: "1"})

    def run(text, module="road_generator", cls="RoadGenerator"):
        return subprocess.run([sys.executable, "-c", HELD.format(module=module, cls=cls)], input=text,
                              capture_output=True, text=True, env=env, timeout=120)
    for text, module, cls, out in (("go\n", "road_generator", "RoadGenerator", "released False\n"),
                                   ("go\n", "strut_controller", "StrutController", "released True\n"),
                                   ("", "road_generator", "RoadGenerator", ""),
                                   ("stop\n", "road_generator", "RoadGenerator", "")):
        done = run(text, module, cls)
        assert (done.returncode, done.stdout) == (0, out), done.stderr
