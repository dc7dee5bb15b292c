"""The launcher's stop: a child that ignores SIGINT and SIGTERM is killed and named, one that
stops on SIGINT is not (a stop that hangs cannot hide behind the SIGKILL)."""

import subprocess
import sys

from suspension_ros.launch import stop_all

CHILD = """
import signal, sys, time
if sys.argv[1] == "stubborn":
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
else:
    signal.signal(signal.SIGINT, lambda *_: sys.exit(0))
print("up", flush=True)
time.sleep(120)
"""


def test_a_child_that_ignores_sigint_and_sigterm_is_killed_and_named(tmp_path):
    procs = {}
    for name in ("/stubborn", "/polite"):
        log = open(tmp_path / f"{name[1:]}.log", "w")
        procs[name] = (subprocess.Popen([sys.executable, "-c", CHILD, name[1:]], stdout=subprocess.PIPE,
                                        text=True), log)
    for p, _ in procs.values():
        assert p.stdout.readline() == "up\n"   # its handlers are in place
    lines = []
    stop_all(procs, grace=0.5, echo=lines.append)
    assert procs["/stubborn"][0].returncode == -9 and procs["/polite"][0].returncode == 0
    for p, _ in procs.values():
        p.stdout.close()
    assert len(lines) == 1 and "/stubborn" in lines[0] and "/polite" not in lines[0] and "killed" in lines[0], lines
