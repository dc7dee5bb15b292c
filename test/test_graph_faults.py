"""What the graph promises when something goes wrong, shown on short multi-process runs:

- a strut controller SIGKILLed mid-run: the run completes, its corner holds its last command and
  then goes passive (u = 0), and the report lists the fault intervals;
- a bad parameter set on a running node is refused with its reason;
- the plant SIGKILLed: the launcher stops everything and fails the run naming the plant;
- SIGINT to `suspension-sil run`: every process stops and the bag is complete;
- the recorder SIGKILLed: the launcher fails the run naming the recorder, the bag reads up to
  the last flush and `suspension-sil bag recover` rebuilds a complete, indexed file;
- slow is not dead: under two busy loops, with cold numba caches and nodes stopped for seconds,
  lockstep gives the batch numbers and no fault.

Each graph runs in a ROS domain of its own with localhost discovery (conftest's `ros_domain`). A
test in the same process watches /clock with its own rclpy context to time the kills and to call
the parameter services. Every process a test started is gone at its end (checked in /proc), and
the Fast DDS shared-memory files its processes had open and left behind in /dev/shm are removed:
with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST rmw_fastrtps sets up shared memory itself
(FASTDDS_BUILTIN_TRANSPORTS=UDPv4 does not turn it off), so a SIGKILL leaves files there.
"""

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")

from mcap.reader import make_reader  # noqa: E402

from support import (  # noqa: E402
    Probe,
    alive,
    descendants,
    in_thread,
    joined,
    open_files,
    preset_config,
    processes,
    recover_with_cli,
    topic_counts,
    wait_for,
)
from suspension_bag import read_messages  # noqa: E402
from suspension_ros import topics as T  # noqa: E402
from suspension_ros.launch import graph_env, graph_plan, launch  # noqa: E402
from suspension_sil.cli import main as cli  # noqa: E402
from suspension_sil.report import build_report  # noqa: E402

KILL_AT = 0.3          # sim time [s] at which a process is killed
REPLACE_AT = 0.5       # sim time [s] at which a replacement process is brought up
DURATION = 1.0         # sim time of every run [s]
#: sim time [s] of a run the test ends early (kill, Ctrl-C): the test's probe must see /clock pass
#: KILL_AT before the run could end, however long its discovery of the plant takes
INTERRUPTED = 5.0
DT = 1e-3              # control period of the paper preset [s]


# ---------------------------------------------------------------- processes

def _shm_files(pid):
    """/dev/shm files a process has mapped or open."""
    out = set()
    try:
        with open(f"/proc/{pid}/maps") as f:
            for line in f:
                i = line.find("/dev/shm/")
                if i >= 0:
                    out.add(line[i:].split(" (deleted)")[0].strip())
        out.update(t for t in open_files(pid) if t.startswith("/dev/shm/"))
    except OSError:
        pass
    return out


def _is_node(argv, module, namespace, name=None):
    return module in argv and f"__ns:={namespace}" in argv and (name is None or f"__node:={name}" in argv)


class Watch:
    """Follows the processes this test started (the descendants of the test process: nodes, and
    `suspension-sil run` with its nodes) on a thread: their argv and the /dev/shm files they and
    the test's own probe have open. `cleanup()` removes the ones left behind that no live
    process uses, with their companions (`_el` lock file, `sem.*_mutex`)."""

    def __init__(self):
        self.root = os.getpid()
        self.seen = {}
        self.shm = set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self._stop.is_set():
            self.scan()
            self._stop.wait(0.25)

    def scan(self):
        self.shm |= _shm_files(self.root)
        for pid, argv in descendants(self.root).items():
            self.seen.setdefault(pid, argv)
            self.shm |= _shm_files(pid)

    def find(self, module, namespace, name=None):
        """PID of the live descendant running `module` in `namespace` (as node `name`; waits up to 30 s)."""
        return wait_for(lambda: next((pid for pid, argv in descendants(self.root).items()
                                      if _is_node(argv, module, namespace, name)), None),
                        30, f"a process of {module} in {namespace}", interval=0.02)

    def kill(self, module, namespace, name=None):
        """SIGKILL one node; returns (pid, wall time of the kill [ns])."""
        self.scan()
        pid = self.find(module, namespace, name)
        self.shm |= _shm_files(pid)  # what it has open is what a kill leaves behind
        t = time.time_ns()
        os.kill(pid, signal.SIGKILL)
        return pid, t

    def still_alive(self):
        """(pid, module) of every process seen that is still running."""
        return [(pid, argv[1:3]) for pid, argv in self.seen.items() if alive(pid)]

    def cleanup(self):
        in_use = set()
        for pid in processes():
            in_use |= _shm_files(pid)
        for path in self.shm:
            if path in in_use or not os.path.basename(path).startswith("fastrtps_"):
                continue
            base = os.path.basename(path)
            base = base[:-3] if base.endswith("_el") else base
            for name in (base, base + "_el", f"sem.{base}_mutex"):
                try:
                    os.remove(os.path.join("/dev/shm", name))
                except FileNotFoundError:
                    pass

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.cleanup()


def _statuses(bag):
    """{node: [(level, message, values)] of each /diagnostics status it published, oldest first}."""
    statuses = {}
    for m in read_messages(bag, [T.DIAGNOSTICS]):
        for st in m.message.status:
            statuses.setdefault(st.name, []).append(T.diagnostic_status(st))
    return statuses


def _config(sets=()):
    return preset_config("paper", ["road_generator.kind=paper", "road_generator.seed=1", *sets])


@contextlib.contextmanager
def _run_cli(out, domain, *extra, duration=DURATION):
    """`suspension-sil run` as a subprocess (its own session, like a terminal's job); killed
    with its session if the test fails before it ends."""
    cmd = [sys.executable, "-m", "suspension_sil", "run", "--duration", repr(duration), "--out", str(out),
           "--domain-id", str(domain), *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()


def _finish(proc, timeout=90):
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        stdout, stderr = proc.communicate()
        raise AssertionError(f"suspension-sil run did not end within {timeout} s:\n{stderr}") from None
    return proc.returncode, stdout, stderr


def _no_tracebacks(out):
    """No node died of an exception, on its way out either (its log is its stdout and stderr)."""
    logs = sorted((out / "logs").glob("*.log"))
    assert len(logs) >= 7  # a log per node of the smallest graph here (the passive controller: no body node)
    for log in logs:
        text = log.read_text(errors="replace")
        assert "Traceback" not in text, f"{log.name}:\n{text[-2000:]}"


def _complete(path):
    """The file has its summary (a truncated one makes the mcap reader raise)."""
    with open(path, "rb") as f:
        try:
            return make_reader(f).get_summary() is not None
        except Exception:  # noqa: BLE001 - whatever the mcap reader raises on a cut file
            return False


# ---------------------------------------------------------------- a strut controller dies; parameters

@pytest.fixture(scope="module")
def strut_killed(tmp_path_factory, ros_domain):
    """A 1 s lockstep run whose /fr strut controller is SIGKILLed at t = 0.3 s, after parameter
    requests to running nodes. The valve dead zone is zero so that a held command shows in the
    applied flow. No timeout is set: the plant learns of the death from the launcher."""
    out = tmp_path_factory.mktemp("strut_killed")
    config = _config(["road_generator.power=1", "valve.dead_zone_left=0", "valve.dead_zone_right=0"])
    (out / "params.yaml").write_text(config.to_ros_yaml())
    plan = graph_plan("sliding", DURATION, out / "params.yaml", out / "run.mcap")
    domain = ros_domain()
    requests = {
        "time_constant=-1": ("/fl/strut_controller", {"time_constant": -1.0}),
        "time_constant=0": ("/fl/strut_controller", {"time_constant": 0.0}),
        "time_constant=0.5ms": ("/fl/strut_controller", {"time_constant": 5e-4}),
        "substeps": ("/plant", {"substeps": 8}),
        "missing_ticks_passive=0": ("/plant", {"missing_ticks_passive": 0}),
        "live_rate_hz=20": ("/metrics", {"live_rate_hz": 20.0}),
        "time_constant=0.02": ("/fl/strut_controller", {"time_constant": 0.02}),
    }
    with Watch() as watch, Probe(domain) as probe:
        def params():
            probe.wait_sim(0.0)
            answers = {}
            for key, (node, values) in requests.items():
                answers[key] = probe.set_parameters(node, values)
                if key == "live_rate_hz=20":
                    answers["live_rate_set_ns"] = time.time_ns()
            return answers

        def kill():
            sim = probe.wait_sim(KILL_AT)
            pid, _ = watch.kill("suspension_ros.nodes.strut_controller", "/fr")
            return sim, pid

        params_box, kill_box = in_thread(params), in_thread(kill)
        launched = launch(plan, str(out), domain, timeout=120)
        answers, (kill_sim, pid) = joined(params_box), joined(kill_box)
    report = build_report(out / "run.mcap", config, "sliding", "lockstep", launched["nodes"], DURATION)
    return {"out": out, "launched": launched, "report": report, "answers": answers, "kill_sim": kill_sim,
            "pid": pid, "watch": watch}


def test_strut_kill_run_completes_and_reports_the_fault(strut_killed):
    launched, report = strut_killed["launched"], strut_killed["report"]
    assert launched["dead"] == {"/fr/strut_controller": -signal.SIGKILL}
    assert not strut_killed["watch"].still_alive()
    _no_tracebacks(strut_killed["out"])
    # the bag is complete and reads
    assert _complete(strut_killed["out"] / "run.mcap")
    counts = topic_counts(strut_killed["out"] / "run.mcap")
    n = int(round(DURATION / DT))
    assert counts["/plant/corners"] == n + 1 and counts["/body/accel"] == n + 1
    assert counts["/fr/valve_command"] < n + 1 and counts["/fl/valve_command"] == n + 1
    # nothing dropped; the dead node never said how many commands it sent in all
    for name, entry in report["topics"].items():
        if name == "/fr/valve_command":
            assert entry == {"type": "sensor_msgs/msg/JointState", "expected": None,
                             "recorded": counts[name]}, entry
        else:
            assert entry["expected"] == entry["recorded"] == counts.get(name, 0), (name, entry)
    # the fault intervals of fr: held for missing_ticks_passive (5) ticks, then passive to the end
    faults = report["faults"]
    fr = [f for f in faults if f["corner"] == "fr"]
    assert [f["kind"] for f in fr] == ["held", "passive"], faults
    held, passive = fr
    kill_sim = strut_killed["kill_sim"]
    assert kill_sim >= KILL_AT
    assert kill_sim <= held["start"] < kill_sim + 0.1, (kill_sim, held)
    assert held["end"] == pytest.approx(held["start"] + 4 * DT)
    assert passive["start"] == pytest.approx(held["end"] + DT)
    assert passive["end"] == pytest.approx((n - 1) * DT)
    # the live corners are waited for, however the machine stalls after the kill: no fault
    assert all(f["corner"] == "fr" for f in faults), faults
    assert [(e["node"], e["event"], e["reason"]) for e in report["lost_nodes"]] == \
        [("/fr/strut_controller", "exited", f"process exited with code {-signal.SIGKILL}")]
    # heard once the plant had passed the kill, by a recorder at most recorder_lag (20) ticks behind it
    assert kill_sim - 20 * DT <= report["lost_nodes"][0]["t"] <= DURATION, report["lost_nodes"]
    assert report["node_status"]["/plant"]["level"] == 1  # a warning: the run had faults
    # report.json's schema: every fault is {"corner", "kind", "start", "end"}
    assert all(set(f) == {"corner", "kind", "start", "end"} for f in json.loads(json.dumps(faults)))


def test_dead_strut_holds_its_last_command_then_goes_passive(strut_killed):
    bag = strut_killed["out"] / "run.mcap"
    held = strut_killed["report"]["faults"][0]
    m = int(round(held["start"] / DT))                 # first tick without a command from /fr
    commands = {T.stamp_tick(x.message.header.stamp, int(DT * 1e9)): x.message.velocity[0]
                for x in read_messages(bag, [T.corner_topic("fr", T.VALVE_COMMAND)])}
    assert m - 1 <= max(commands) <= m  # (a command the recorder got as the process died, not the plant)
    last = commands[m - 1]
    assert last != 0.0
    applied = strut_killed["report"]["traces"]["valve_flow"][:, 0]   # tick k: flow applied over [k-1, k]
    # the dead zone is zero and the command far from saturation: applied flow = command
    assert applied[m] == pytest.approx(last, rel=1e-12)
    assert np.all(applied[m + 1:m + 6] == last)        # held over ticks m .. m + 4
    assert np.all(applied[m + 6:] == 0.0)              # passive from tick m + 5 on
    assert np.any(applied[1:m] != 0.0)
    # the other corners kept their controllers
    for i in range(1, 4):
        assert np.count_nonzero(strut_killed["report"]["traces"]["valve_flow"][m + 6:, i]) > 0


def test_bad_parameters_are_refused_with_their_reason(strut_killed):
    answers = strut_killed["answers"]

    def refused(key, *words):
        (result,) = answers[key]
        assert not result.successful, key
        for w in words:
            assert w in result.reason, (key, result.reason)

    refused("time_constant=-1", "time_constant", "out of range")           # the descriptor's range
    refused("time_constant=0", "time_constant", "(0, 1]")                  # open bound: our check
    refused("time_constant=0.5ms", "time_constant", "control period")      # the law's own check
    refused("substeps", "substeps", "read-only")
    refused("missing_ticks_passive=0", "missing_ticks_passive", "out of range")
    (result,) = answers["time_constant=0.02"]  # a valid value is taken (the law is rebuilt)
    assert result.successful, result.reason


def test_a_setting_the_law_refuses_at_start_stops_the_node_with_its_reason(ros_domain):
    # in range for the schema, refused by the law: configure fails, and the node must not go on
    # to activate (rcl: "transition is not registered") but exit naming itself and the reason
    proc = subprocess.run([sys.executable, "-m", "suspension_ros.nodes.strut_controller", "--ros-args",
                           "-r", "__ns:=/fr", "-p", "time_constant:=0.0005"],
                          env=graph_env(ros_domain()), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1, proc.stderr
    assert "/fr/strut_controller: configure refused: time_constant" in proc.stderr
    assert "control period" in proc.stderr and "Traceback" not in proc.stderr + proc.stdout


def test_accepted_parameter_takes_effect(strut_killed):
    (result,) = strut_killed["answers"]["live_rate_hz=20"]
    assert result.successful, result.reason
    since = strut_killed["answers"]["live_rate_set_ns"]
    times = [m.publish_time_ns for m in read_messages(strut_killed["out"] / "run.mcap", [T.COMFORT])]
    after = np.diff([t for t in times if t > since + 0.2e9]) * 1e-9
    assert after.size >= 3, times
    assert np.median(after) < 0.1  # 20 Hz, not the 2 Hz it started with


# ---------------------------------------------------------------- watchdog, injected faults, no body controller

IMPLAUSIBLE = "/rl/valve_command.flow:bias=1"          # 1 m^3/s: a thousand times u_max
DROPS = "/fl/valve_command:drop=0.3,seed=2"


@pytest.fixture(scope="module")
def watchdog(tmp_path_factory, ros_domain):
    """A 1 s lockstep run whose rl commands are implausible (injected bias), whose fl commands are
    dropped at the plant by a seeded pattern, and whose body controller is SIGKILLed at 0.3 s and
    replaced at 0.5 s by another law's process (skyhook), started beforehand unconfigured and
    brought up through its lifecycle."""
    out = tmp_path_factory.mktemp("watchdog")
    config = _config(["road_generator.power=1", "valve.dead_zone_left=0", "valve.dead_zone_right=0"])
    (out / "params.yaml").write_text(config.to_ros_yaml())
    # no timeout: the struts give the killed body up when the launcher says it died, and the
    # recorder does not wait for its final status then
    plan = graph_plan("sliding", DURATION, out / "params.yaml", out / "run.mcap", faults=[IMPLAUSIBLE, DROPS])
    domain = ros_domain()
    body = next(spec for spec in plan if spec.fqn == "/body_controller")
    args = [a.replace("controller:=sliding", "controller:=skyhook").replace("__node:=body_controller",
                                                                             "__node:=body_skyhook")
            for a in body.ros_args] + ["-p", "autostart:=false"]
    log = open(out / "body_skyhook.log", "w")
    spare = subprocess.Popen([sys.executable, "-m", body.module, *args], env=graph_env(domain), stdout=log,
                             stderr=subprocess.STDOUT)
    with Watch() as watch, Probe(domain) as probe:
        def kill_and_replace():
            from lifecycle_msgs.msg import Transition

            from suspension_sil.commands.swap import SwapClient
            # discovered before the run needs it: bringing the spare up then takes milliseconds, not
            # the seconds a new participant's discovery may take while the graph runs to its end
            client = SwapClient(domain)
            try:
                assert client.lifecycle("/body_skyhook", 30.0) == "unconfigured"
                sim = probe.wait_sim(KILL_AT)
                watch.kill("suspension_ros.nodes.body_controller", "/", "body_controller")
                probe.wait_sim(REPLACE_AT)
                for t in (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE):
                    client.transition("/body_skyhook", t, 20.0)
            finally:
                client.close()
            return sim

        kill_box = in_thread(kill_and_replace)
        try:
            launched = launch(plan, str(out), domain, timeout=120, guests=["/body_skyhook"])
            kill_sim = joined(kill_box)
        finally:
            spare.send_signal(signal.SIGINT)
            spare.wait(10)
            log.close()
    report = build_report(out / "run.mcap", config, "sliding", "lockstep", launched["nodes"], DURATION)
    statuses = _statuses(out / "run.mcap")
    requests = [T.stamp_tick(m.message.header.stamp, int(DT * 1e9))
                for m in read_messages(out / "run.mcap", [T.corner_topic("fr", T.REQUESTED_FORCE)])]
    return {"out": out, "launched": launched, "report": report, "kill_sim": kill_sim, "statuses": statuses,
            "watch": watch, "requests": requests, "spare_code": spare.returncode}


def test_implausible_command_closes_the_valve_and_says_so(watchdog):
    report = watchdog["report"]
    n = int(round(DURATION / DT))
    rl = [f for f in report["faults"] if f["corner"] == "rl"]
    assert rl == [{"corner": "rl", "kind": "implausible", "start": 0.0, "end": pytest.approx((n - 1) * DT)}]
    assert np.all(report["traces"]["valve_flow"][1:, 2] == 0.0)
    said = [msg for level, msg, _ in watchdog["statuses"]["/plant"] if level == 1]
    assert any("rl implausible since t = 0.0000 s" in msg for msg in said), said


def test_dropped_commands_hold_the_last_one_without_a_fault(watchdog):
    from suspension_ros.fault_injection import ReceivedTopic, parse_faults
    n = int(round(DURATION / DT))
    dropped = ReceivedTopic(parse_faults(DROPS), "/fl/valve_command", n).dropped
    applied = watchdog["report"]["traces"]["valve_flow"][:, 1]     # tick k + 1: applied over [t_k, t_k+1]
    before = int(KILL_AT / DT)     # before the body controller is killed: nothing else disturbs fl
    ticks = [k for k in range(1, before) if dropped[k]]
    assert len(ticks) > 0.2 * before
    assert all(applied[k + 1] == applied[k] for k in ticks)
    assert sum(applied[k + 1] != applied[k] for k in range(1, before) if not dropped[k]) > 0.5 * before
    assert not [f for f in watchdog["report"]["faults"] if f["corner"] == "fl" and f["start"] < KILL_AT]


def test_without_the_body_controller_the_struts_hold_the_static_force(watchdog):
    assert watchdog["launched"]["dead"] == {"/body_controller": -signal.SIGKILL}
    # the report lists the body controller's loss, which no corner of the plant's is
    lost = watchdog["report"]["lost_nodes"]
    assert [(e["node"], e["event"], e["reason"]) for e in lost] == \
        [("/body_controller", "exited", f"process exited with code {-signal.SIGKILL}")], lost
    assert watchdog["kill_sim"] - 20 * DT <= lost[0]["t"] <= DURATION, lost
    assert not watchdog["watch"].still_alive() and watchdog["spare_code"] == 0
    _no_tracebacks(watchdog["out"])
    said = [(level, msg) for level, msg, v in watchdog["statuses"]["/fr/strut_controller"] if v.get("body_lost")]
    assert said and all(level == 1 and "static force" in msg for level, msg in said)
    n = int(round(DURATION / DT))
    for c in T.CORNERS:
        level, message, values = watchdog["statuses"][f"/{c}/strut_controller"][-1]
        assert values["finished"] and not values["body_lost"], values   # back under a body law at the end
        assert values["request_tick"] == n, values   # lockstep: the last tick waited for its request
        assert 50 < values["static_force_ticks"] < (1.0 - KILL_AT) / DT, values
    # the car rides on the struts, not on the bump stops
    assert max(watchdog["report"]["metrics"]["stroke_usage_max"]) < 1.0


def test_another_laws_process_takes_over_while_the_graph_runs(watchdog):
    n = int(round(DURATION / DT))
    ticks = set(watchdog["requests"])
    # the outage: the ticks without a recorded request from the kill on (tick 0 left out: once in
    # several full-suite runs the recorder missed the first request of the body while the spare
    # node was discovering; the takeover is what is tested here)
    start = next(k for k in range(1, n + 1) if k not in ticks)
    end = next((k for k in range(start, n + 1) if k in ticks), None)      # the skyhook body's first request
    assert KILL_AT <= start * DT < watchdog["kill_sim"] + 0.1              # the old body stopped at the kill
    assert end is not None and REPLACE_AT <= end * DT
    # to the end: what lockstep guarantees is that every strut waited for the last tick's request
    # (the spare is outside the graph, so the recorder does not wait for its last messages)
    assert all(watchdog["statuses"][f"/{c}/strut_controller"][-1][2]["request_tick"] == n for c in T.CORNERS)


# ---------------------------------------------------------------- slow is not dead

STOP_S = 2.0   # wall time [s] a node is stopped (SIGSTOP) before it is resumed


def _stop_for(pid, seconds):
    os.kill(pid, signal.SIGSTOP)
    try:
        time.sleep(seconds)
    finally:
        os.kill(pid, signal.SIGCONT)


def test_lockstep_under_load_with_stopped_nodes_and_cold_caches_equals_batch(tmp_path, ros_domain, monkeypatch):
    """Two CPU-bound busy loops for the whole run, an empty numba cache (every node compiles its
    kernels at its first step), a strut controller and then the body controller each stopped for
    2 s and resumed: lockstep gives the batch run's numbers to 1e-9, and the report has no fault
    and no lost node."""
    from suspension_config.scenario import scenario_road
    from suspension_sil.simulate import evaluate, run
    config = _config(["road_generator.power=0.01"])
    (tmp_path / "params.yaml").write_text(config.to_ros_yaml())
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba_cache"))   # the nodes inherit it
    plan = graph_plan("sliding", DURATION, tmp_path / "params.yaml", tmp_path / "run.mcap")
    domain = ros_domain()
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        with Watch() as watch, Probe(domain) as probe:
            def stop_and_resume():
                probe.wait_sim(KILL_AT)
                _stop_for(watch.find("suspension_ros.nodes.strut_controller", "/rl"), STOP_S)
                probe.wait_sim(REPLACE_AT)
                _stop_for(watch.find("suspension_ros.nodes.body_controller", "/", "body_controller"), STOP_S)
                return probe.sim

            box = in_thread(stop_and_resume)
            launched = launch(plan, str(tmp_path), domain)
            assert joined(box) < DURATION   # both stops happened inside the run
    finally:
        for p in busy:
            p.kill()
            p.wait()
    assert not launched["dead"] and not watch.still_alive()
    assert launched["wall_time_s"] > 2 * STOP_S and any((tmp_path / "numba_cache").rglob("*.nbi"))
    report = build_report(tmp_path / "run.mcap", config, "sliding", "lockstep", launched["nodes"], DURATION)
    road = scenario_road(config, DURATION)[None]
    active = run(config, "sliding", road)
    expected = evaluate(config, active, run(config, "passive", road, start=active.start))
    assert report["faults"] == [] and report["lost_nodes"] == []
    assert report["Jc"] == pytest.approx(expected["Jc"], rel=1e-9)
    assert report["Ja"] == pytest.approx(expected["Ja"], rel=1e-9)
    for key, value in expected["metrics"].items():
        assert np.allclose(report["metrics"][key], value, rtol=1e-9, atol=0.0), key
    for name in ("heave_acc", "roll_acc", "pitch_acc"):
        got, want = report["traces"][name][1:], active.traces[name][0]
        assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want))), name


def test_a_standby_node_retired_through_its_lifecycle_is_not_waited_for(tmp_path, ros_domain):
    """A standby set whose fr strut controller is deactivated (as `swap --retire` does) once it has
    computed 0.3 s of a 1 s run: lockstep would wait for it forever, but the launcher says it is no
    longer active; the run completes, the selected set's numbers are the batch run's, and the loss
    is in the report."""
    from lifecycle_msgs.msg import Transition
    from sensor_msgs.msg import JointState

    from suspension_config.scenario import scenario_road
    from suspension_sil.commands.swap import SwapClient
    from suspension_sil.simulate import evaluate, run
    config = _config(["road_generator.power=0.01"])
    (tmp_path / "params.yaml").write_text(config.to_ros_yaml())
    plan = graph_plan("sliding", DURATION, tmp_path / "params.yaml", tmp_path / "run.mcap", standby=["adaptive"])
    domain = ros_domain()
    with Watch(), Probe(domain) as probe:
        def retire():
            client = SwapClient(domain)
            try:
                assert client.lifecycle("/adaptive/fr/strut_controller", 60.0) == "active"
                # a standby may lag the plant by standby_lag ticks: retired once it has computed KILL_AT
                probe.wait_stamp("/adaptive/fr/valve_command", JointState, KILL_AT)
                client.transition("/adaptive/fr/strut_controller", Transition.TRANSITION_DEACTIVATE, 20.0)
            finally:
                client.close()

        box = in_thread(retire)
        launched = launch(plan, str(tmp_path), domain, timeout=120)
        joined(box)
    report = build_report(tmp_path / "run.mcap", config, "sliding", "lockstep", launched["nodes"], DURATION)
    assert [(e["node"], e["event"], e["reason"]) for e in report["lost_nodes"]] == \
        [("/adaptive/fr/strut_controller", "inactive", "lifecycle: deactivating (no longer active)")]
    assert report["faults"] == [] and not launched["dead"]
    n = int(round(DURATION / DT))
    ticks = [T.stamp_tick(m.message.header.stamp, int(DT * 1e9))
             for m in read_messages(tmp_path / "run.mcap", ["/adaptive/fr/valve_command"])]
    # it stopped when it was retired: a command of tick k needs the plant's state of tick k, and the
    # plant hears of the loss (from the launcher, after the node's transition) no earlier; the probe's
    # own /clock may lag the plant by ticks on a loaded machine, so the bound is the plant's word
    heard = [values["tick"] for _, _, values in _statuses(tmp_path / "run.mcap")["/plant"]
             if any(e.startswith("/adaptive/fr/strut_controller:") for e in values["lost_nodes"])]
    assert heard and round(KILL_AT / DT) <= max(ticks) <= heard[0] < n
    road = scenario_road(config, DURATION)[None]
    active = run(config, "sliding", road)
    expected = evaluate(config, active, run(config, "passive", road, start=active.start))
    assert report["Jc"] == pytest.approx(expected["Jc"], rel=1e-9) and n == len(report["traces"]["heave_acc"]) - 1


# ---------------------------------------------------------------- the plant dies

def test_plant_killed_fails_the_run_naming_it(tmp_path, ros_domain):
    domain = ros_domain()
    with Watch() as watch, Probe(domain) as probe:
        # the passive controller (no body node, one process fewer) and an early kill: quicker
        with _run_cli(tmp_path, domain, "--controller", "passive", duration=INTERRUPTED) as proc:
            probe.wait_sim(0.1, proc=proc)
            watch.kill("suspension_ros.nodes.plant", "/")
            code, _, stderr = _finish(proc)
    assert code != 0
    assert "node /plant exited with code -9" in stderr, stderr
    assert len(watch.seen) >= 8
    assert not watch.still_alive()
    _no_tracebacks(tmp_path)
    assert _complete(tmp_path / "run.mcap")  # the recorder was stopped cleanly: its bag is complete


# ---------------------------------------------------------------- Ctrl-C

def test_sigint_stops_every_process_and_finishes_the_bag(tmp_path, ros_domain):
    domain = ros_domain()
    with Watch() as watch, Probe(domain) as probe:
        with _run_cli(tmp_path, domain, duration=INTERRUPTED) as proc:
            probe.wait_sim(KILL_AT, proc=proc)
            proc.send_signal(signal.SIGINT)
            code, _, stderr = _finish(proc)
    assert code == 130, stderr
    assert "interrupted" in stderr and "run.mcap" in stderr
    assert len(watch.seen) >= 9
    assert not watch.still_alive()
    _no_tracebacks(tmp_path)
    assert _complete(tmp_path / "run.mcap")
    counts = topic_counts(tmp_path / "run.mcap")
    assert 0.3 / DT <= counts["/clock"] < INTERRUPTED / DT + 1


# ---------------------------------------------------------------- the recorder dies

def test_recorder_killed_bag_reads_and_recovers(tmp_path, capsys, ros_domain):
    domain = ros_domain()
    bag = tmp_path / "run.mcap"
    with Watch() as watch, Probe(domain) as probe:
        with _run_cli(tmp_path, domain, duration=INTERRUPTED) as proc:
            probe.wait_sim(KILL_AT, proc=proc)
            _, killed_ns = watch.kill("suspension_ros.nodes.metrics", "/")
            code, _, stderr = _finish(proc)
    assert code != 0
    assert "node /metrics exited with code -9" in stderr, stderr
    assert not watch.still_alive()
    _no_tracebacks(tmp_path)
    assert not _complete(bag)
    counts = topic_counts(bag, allow_truncated=True)
    last = max(m.publish_time_ns for m in read_messages(bag, allow_truncated=True))
    assert counts.get("/clock", 0) > 0
    assert killed_ns - 0.5e9 <= last <= killed_ns, (killed_ns - last) * 1e-9
    # recover: a complete, indexed file with exactly what the truncated read gave
    assert cli(["bag", "info", str(bag)]) == 0
    assert f"TRUNCATED; run `suspension-sil bag recover {bag}`" in capsys.readouterr().out
    assert recover_with_cli(bag, capsys) == counts
