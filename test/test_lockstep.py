"""The plant's tick gate (suspension_ros.lockstep) driven by plain events, no ROS: what a tick
waits for, that lockstep waits for a live node however long it takes and stops only on evidence
of a lost one, swaps, real-time pacing and the end of the run."""

import numpy as np
import pytest

from suspension_ros.command_selector import CommandSelector
from suspension_ros.lockstep import Done, Hold, Lateness, Lockstep, Ready, Waiting

DT, U_MAX = 1e-3, 1e-3
ALL = tuple(range(4))


def _gate(n=10, sets=("sliding",), realtime=False, missing_ticks_passive=5, standby_lag=20, road=True, **options):
    """A gate of n ticks over a selector of `sets` (the first selected), every road sample in."""
    selector = CommandSelector(list(sets), sets[0], DT, U_MAX, realtime, missing_ticks_passive=missing_ticks_passive,
                               standby_lag=standby_lag)
    gate = Lockstep(n, DT, selector, realtime=realtime, **options)
    for k in range(n + 1 if road else 0):
        gate.road_sample(k, np.zeros(4), 0.0)
    return gate


def _speak(gate, j, k, flow, corners=ALL, now=0.0):
    for i in corners:
        gate.command(j, i, k, flow, now)


def _step(gate, now=0.0):
    commands, _ = gate.take(now)
    assert gate.stepped(now) == ()
    return commands


def test_before_the_start_it_waits_for_road_sample_0():
    gate = _gate(road=False)
    assert gate.ready(0.0) == Waiting(("road",))
    gate.road_sample(0, np.zeros(4), 0.0)
    assert gate.ready(0.0) == Ready()


def test_a_tick_waits_for_every_command_of_the_selected_set_and_road_sample_k_plus_1():
    gate = _gate(road=False)
    gate.road_sample(0, np.zeros(4), 0.0)
    gate.start(0.0)
    assert gate.ready(0.0) == Waiting(("road", "commands"), tuple((0, i) for i in ALL))
    _speak(gate, 0, 0, 1e-4, corners=(0, 1, 2))
    gate.road_sample(1, np.ones(4), 0.0)
    assert gate.ready(0.0) == Waiting(("commands",), ((0, 3),))
    _speak(gate, 0, 0, 2e-4, corners=(3,))
    assert gate.ready(0.0) == Ready()
    commands, road = gate.take(0.0)
    assert commands.u == (1e-4, 1e-4, 1e-4, 2e-4) and list(road) == [1.0] * 4


def test_a_command_of_another_tick_does_not_count():
    gate = _gate()
    gate.start(0.0)
    _speak(gate, 0, 1, 1e-4)      # early: tick 1's
    assert gate.ready(0.0) == Waiting(("commands",), tuple((0, i) for i in ALL))


def test_a_tick_waits_for_the_recorder_ack_of_k_minus_lag():
    lag, n = 3, 12
    gate = _gate(n=n, recorder_lag=lag)
    gate.start(0.0)
    for k in range(n):
        _speak(gate, 0, k, 1e-4)
        if k - lag > gate.acked:  # tick k needs the acknowledgement of k - lag
            assert gate.ready(0.0) == Waiting(("recorder",))
            gate.recorder_ack(k - lag - 1, 0.0)
            assert gate.ready(0.0) == Waiting(("recorder",))
            gate.recorder_ack(k - lag, 0.0)
        assert gate.ready(0.0) == Ready(), k
        _step(gate)
    assert gate.acked == n - 1 - lag


@pytest.mark.parametrize("passive_after", [1, 3])
def test_a_lost_corner_is_held_then_passive_from_tick_k0_plus_n(passive_after):
    k0 = 2
    gate = _gate(missing_ticks_passive=passive_after, command_timeout=0.5, startup_timeout=0.5)
    gate.start(0.0)
    for k in range(k0):
        _speak(gate, 0, k, 1e-4)
        _step(gate)
    _speak(gate, 0, k0, 1e-4, corners=(0, 1, 2))       # rr is silent from k0 on
    for now in (0.0, 1.0, 1e6):                          # however long: a live node is waited for
        gate.expire(now)
        assert gate.ready(now) == Waiting(("commands",), ((0, 3),))
    gate.lose(0, 3)                                      # the evidence: its node is lost
    for k in range(k0, k0 + passive_after + 2):
        if k > k0:
            _speak(gate, 0, k, 1e-4, corners=(0, 1, 2))
        assert gate.ready(1e6) == Ready()                # not waited for
        u = _step(gate, 1e6).u
        assert u[3] == (1e-4 if k < k0 + passive_after else 0.0), k
    faults = [(f["kind"], round(f["start"] / DT), round(f["end"] / DT)) for f in gate.selector.faults]
    assert faults == [("held", k0, k0 + passive_after - 1), ("passive", k0 + passive_after, k0 + passive_after + 1)]


def test_a_lost_node_is_back_only_with_a_command_of_a_tick_after_it_was_lost():
    gate = _gate(n=20)
    gate.start(0.0)
    for k in range(3):
        _speak(gate, 0, k, 1e-4)
        _step(gate)
    gate.lose(0, 3)                      # lost while tick 3 is waited for
    _speak(gate, 0, 3, 1e-4)             # its last command, still in flight: used, but not a sign of life
    _step(gate)
    _speak(gate, 0, 4, 1e-4, corners=(0, 1, 2))
    assert gate.ready(0.0) == Ready()    # tick 4 does not wait for the dead node
    _step(gate)
    _speak(gate, 0, 5, 1e-4)             # a tick it cannot have computed before it was lost: it is back
    _step(gate)
    _speak(gate, 0, 6, 1e-4, corners=(0, 1, 2))
    assert gate.ready(0.0) == Waiting(("commands",), ((0, 3),))


def test_lockstep_has_no_timeouts_real_time_tick_0_waits_startup_timeout():
    lock, real = _gate(startup_timeout=30.0), _gate(realtime=True, startup_timeout=30.0)
    for gate in (lock, real):
        gate.start(100.0)
        gate.expire(101.0)
        assert isinstance(gate.ready(101.0), Waiting)
    lock.expire(1e9)
    assert isinstance(lock.ready(1e9), Waiting)
    real.expire(130.5)
    assert real.ready(130.5) == Hold(tuple((0, i) for i in ALL))


def test_a_swap_scheduled_at_tick_k_applies_set_b_from_k_and_not_before():
    swap_tick = 4
    gate = _gate(sets=("sliding", "adaptive"), schedule=[(swap_tick, "adaptive")])
    gate.start(0.0)
    for k in range(8):
        _speak(gate, 0, k, 1e-4)
        if k == swap_tick:   # pending from the tick's start: it waits for the new set's commands too
            assert gate.ready(0.0) == Waiting(("commands",), tuple((1, i) for i in ALL))
        _speak(gate, 1, k, 2e-4)
        assert gate.ready(0.0) == Ready()
        commands = _step(gate)
        assert commands.u == ((1e-4,) * 4 if k < swap_tick else (2e-4,) * 4), k
        assert commands.swap == ({"t": swap_tick * DT, "from": "sliding", "to": "adaptive", "tick": swap_tick,
                                  "gap_s": 0.0} if k == swap_tick else None)


def test_a_scheduled_swap_at_tick_0_is_pending_from_the_start():
    gate = _gate(sets=("sliding", "adaptive"), schedule=[(0, "adaptive")])
    assert gate.start(0.0) == ()
    _speak(gate, 0, 0, 1e-4)
    assert gate.ready(0.0) == Waiting(("commands",), tuple((1, i) for i in ALL))
    _speak(gate, 1, 0, 2e-4)
    assert _step(gate).u == (2e-4,) * 4


def test_a_standby_more_than_standby_lag_behind_holds_the_tick_until_its_node_is_lost():
    lag = 2
    gate = _gate(sets=("sliding", "adaptive"), standby_lag=lag, command_timeout=0.5)
    gate.start(0.0)
    for k in range(lag + 2):
        _speak(gate, 0, k, 1e-4)
        if k == 0:
            _speak(gate, 1, 0, 2e-4)   # it spoke once, then stops
        if k - lag > 0:
            gate.expire(1e6)
            assert gate.ready(1e6) == Waiting(("standby",))   # slow, however slow, is waited for
            gate.lose(1, 2)                                    # evidence: one of its nodes is lost
        assert gate.ready(1e6) == Ready(), k
        _step(gate)
    assert "lost the node of corner(s) rl" in gate.selector.refusal("adaptive", gate.k, 0.6)
    _speak(gate, 1, gate.k, 2e-4)      # every node back, up to date: it can be selected
    assert gate.selector.refusal("adaptive", gate.k, 0.6) is None


def test_real_time_waits_for_tick_0_commands_then_paces_to_the_wall_clock():
    gate = _gate(realtime=True, recorder_lag=5)   # real time waits for no recorder
    gate.start(0.0)
    assert gate.ready(0.0) == Waiting(("commands",), tuple((0, i) for i in ALL))
    _speak(gate, 0, 0, 1e-4)
    t1 = 1.0
    gate.take(t1)
    gate.stepped(t1)                 # tick k is due at (t1 - dt) + (k + 1) dt
    assert gate.ready(t1 + 0.4 * DT) == Waiting(("wall clock",))
    assert gate.ready(t1 + 0.6 * DT) == Ready()    # half a period early is on time, without commands
    gate.take(t1 + 0.6 * DT)
    gate.stepped(t1 + 0.6 * DT)
    gate.take(t1 + 3.5 * DT)         # tick 2 was due at t1 + 2 dt: 1.5 periods late, a deadline miss
    gate.stepped(t1 + 3.5 * DT)
    timing = gate.timing(t1 + 4 * DT)
    assert timing["deadline_misses"] == 1
    assert timing["jitter_max_s"] == pytest.approx(1.5 * DT) and timing["jitter_mean_s"] == pytest.approx(0.95 * DT)


@pytest.mark.parametrize("values", [
    np.random.default_rng(7).lognormal(np.log(2e-4), 1.5, 20001),  # a run's spread, a tail to seconds
    np.r_[np.zeros(990), np.full(10, 0.5)],                        # on time but for a 1 % tail
    np.array([3e-4]),
    np.zeros(5),
], ids=["lognormal", "tail", "one", "zeros"])
def test_the_lateness_p99_is_the_nearest_rank_percentile_to_one_per_cent(values):
    lateness = Lateness()
    for v in values:
        lateness.add(float(v))
    exact = np.percentile(values, 99, method="inverted_cdf")
    assert exact <= lateness.p99() <= max(1.01 * exact, Lateness.FLOOR_S)
    assert lateness.p99() <= lateness.max == values.max()
    assert lateness.count == len(values) and lateness.total == pytest.approx(values.sum())


def test_the_run_ends_after_tick_n_has_its_commands_and_the_recorder_acknowledged_it():
    n = 2
    gate = _gate(n=n, recorder_lag=5)
    gate.start(0.0)
    for k in range(n):
        _speak(gate, 0, k, 1e-4)
        _step(gate)
    assert gate.ready(0.0) == Waiting(("commands", "recorder"), tuple((0, i) for i in ALL))
    _speak(gate, 0, n, 1e-4)
    gate.recorder_ack(n - 1, 0.0)
    assert gate.ready(0.0) == Waiting(("recorder",))
    gate.recorder_ack(n, 0.0)
    assert gate.ready(0.0) == Done()


def test_an_input_silent_for_input_timeout_is_named_commands_are_not_inputs():
    assert _gate(road=False).silent(1e9) is None   # off by default: the launcher's evidence ends such a run
    gate = _gate(road=False, input_timeout=2.0, recorder_lag=1, startup_timeout=1e6)
    assert gate.silent(3.0) == "road sample 0 (is road_generator running?)"
    gate.road_sample(0, np.zeros(4), 10.0)
    gate.start(10.0)
    gate.road_sample(1, np.zeros(4), 10.0)
    assert gate.silent(100.0) is None          # waiting for commands only: controllers are lost on evidence only
    for k in range(2):
        _speak(gate, 0, k, 1e-4)
        gate.road_sample(k + 2, np.zeros(4), 10.0)
        _step(gate, 10.0)
    _speak(gate, 0, 2, 1e-4)                   # tick 2 needs the recorder's acknowledgement of tick 1
    assert gate.silent(11.9) is None
    assert gate.silent(12.1) == "recorder acknowledgement of t = 0.0010 s (is metrics running?)"
    gate.recorder_ack(1, 12.1)
    assert gate.silent(12.2) is None
