"""The recorder's decisions without ROS (suspension_ros.recording): acknowledgements, the live
comfort indices against the batch metrics, the end of the run."""

import math

import numpy as np
import pytest

from metrics.comfort import Trace, ja, jc
from suspension_ros.recording import Acknowledgements, LiveComfort, RunEnd

ACTIVE, PASSIVE = "/body/accel", "/passive/body/accel"


def test_the_oldest_topic_is_acknowledged_every_n_ticks():
    acks = Acknowledgements(["/clock", "/road"], every=5)
    due = []
    for k in range(12):
        due += [k] if acks.recorded("/road", k + 2) else []   # the road runs ahead of the clock
        if acks.recorded("/clock", k):
            due.append(k)
            assert acks.take() == k
    assert due == [4, 9]              # ticks 4 and 9: every 5 ticks of the slowest topic
    assert acks.recorded("/clock", 3) is False   # an old tick changes nothing
    assert acks.take() == 11          # the timer acknowledges the rest, once
    assert acks.take() is None


def test_live_comfort_at_the_end_equals_the_batch_comfort_indices():
    n, dt, warmup = 400, 1e-3, 0.1
    rng = np.random.default_rng(3)
    accelerations = {name: rng.normal(size=(n + 1, 3)) * scale for name, scale in ((ACTIVE, 0.6), (PASSIVE, 1.0))}
    live = LiveComfort(ACTIVE, PASSIVE, n, dt, warmup)
    for k in range(n + 1):
        for name in (ACTIVE, PASSIVE):
            live.add(name, k, accelerations[name][k])
    zeros = np.zeros((n, 4))

    def trace(name):   # tick k + 1 carries trace sample k (the outputs after step k)
        a = accelerations[name][1:]
        return Trace(dt, a[:, 0], a[:, 1], a[:, 2], zeros, zeros, zeros, zeros)

    got_jc, got_ja, last = live.values()
    assert last == n
    assert got_jc == pytest.approx(jc(trace(ACTIVE), trace(PASSIVE), warmup), rel=1e-12)
    assert got_ja == pytest.approx(ja(trace(ACTIVE), trace(PASSIVE), warmup), rel=1e-12)


def test_live_comfort_is_nan_until_both_bodies_are_past_the_warm_up():
    live = LiveComfort(ACTIVE, PASSIVE, 100, 1e-2, 0.1)
    for k in range(50):
        live.add(ACTIVE, k, (1.0, 1.0, 1.0))
    for k in range(11):
        live.add(PASSIVE, k, (2.0, 2.0, 2.0))
    jc_, ja_, last = live.values()
    assert last == 10 and math.isnan(jc_) and math.isnan(ja_)   # tick 11 is the first kept
    live.add(PASSIVE, 11, (2.0, 2.0, 2.0))
    assert live.values() == (0.5, 0.5, 11)
    live.add(ACTIVE, 500, (9.0, 9.0, 9.0))    # beyond the run: left out
    assert live.values() == (0.5, 0.5, 11)


def test_the_run_ends_when_every_final_status_and_message_is_in_or_after_the_timeout():
    end = RunEnd(["/plant", "/road_generator"])
    end.status("/plant", (0, "t = 1 s", {"finished": False, "published": {"/clock": 900}}), 1.0)
    end.status("/elsewhere", (0, "", {"finished": True}), 1.0)          # not of this graph
    assert end.missing() == ["/plant", "/road_generator"] and not end.timed_out(100.0, 3.0)
    end.status("/plant", (0, "finished", {"finished": True, "published": {"/clock": 1001}}), 2.0)
    end.status("/road_generator", (0, "finished", {"finished": True, "published": {"/road": 1001}}), 2.0)
    assert end.expected() == {"/clock": 1001, "/road": 1001}
    assert not end.complete({"/clock": 1001, "/road": 1000})            # one message still on its way
    assert end.complete({"/clock": 1001, "/road": 1001})
    assert not end.timed_out(4.9, 3.0) and end.timed_out(5.1, 3.0)     # from the plant's final status


def test_a_node_known_to_be_gone_is_not_waited_for():
    end = RunEnd(["/plant", "/fr/strut_controller"])
    end.status("/plant", (0, "finished", {"finished": True, "published": {"/clock": 1001}}), 2.0)
    end.status("/fr/strut_controller", (0, "t = 0.3 s", {"finished": False, "published": {"/fr/valve_command": 300}}),
               1.0)
    assert not end.complete({"/clock": 1001, "/fr/valve_command": 300})
    end.gone("/fr/strut_controller")      # the launcher saw its process exit
    assert end.missing() == [] and end.complete({"/clock": 1001, "/fr/valve_command": 300})
    assert not end.complete({"/clock": 1001, "/fr/valve_command": 299})   # what it said it sent is still due
