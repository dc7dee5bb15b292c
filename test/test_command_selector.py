"""The plant's command selection and watchdog (suspension_ros.command_selector), no ROS."""

import math

import pytest

from suspension_ros.command_selector import CommandSelector, TickCommands, parse_swap, parse_swaps, swap_ticks

DT, U_MAX = 1e-3, 1e-3


def _send(sel, j, k, flows, now=0.0):
    for i, f in enumerate(flows):
        sel.receive(j, i, k, f, now, k)


def _apply(sel, k, now=0.0):
    return list(sel.apply(k, now).u)


def test_missing_command_is_held_then_passive_and_comes_back():
    sel = CommandSelector(["sliding"], "sliding", DT, U_MAX, missing_ticks_passive=2)
    _send(sel, 0, 0, [1e-4, 2e-4, 3e-4, 4e-4])
    assert sel.apply(0, 0.0) == TickCommands((1e-4, 2e-4, 3e-4, 4e-4))   # nothing else happened
    changes = {}
    for k in (1, 2, 3, 4):
        _send(sel, 0, k, [1e-4, 2e-4, 3e-4])  # corner rr is silent
        assert sel.missing_corners(k) == ([(0, 3)] if k <= 3 else [])  # passive from tick 3: not waited for
        tick = sel.apply(k, 0.0)
        assert tick.u == (1e-4, 2e-4, 3e-4, 4e-4 if k <= 2 else 0.0)
        changes[k] = [(change, f["kind"]) for change, f in tick.fault_changes]
    _send(sel, 0, 5, [1e-4, 2e-4, 3e-4, 5e-4])
    tick = sel.apply(5, 0.0)
    assert tick.u[3] == 5e-4
    # said once when it opens and once when it closes, not on every tick in between
    assert changes == {1: [("opened", "held")], 2: [], 3: [("closed", "held"), ("opened", "passive")], 4: []}
    assert [(change, f["kind"]) for change, f in tick.fault_changes] == [("closed", "passive")]
    assert [(f["kind"], f["start"], f["end"]) for f in sel.faults] == [("held", 1e-3, 2e-3), ("passive", 3e-3, 4e-3)]


@pytest.mark.parametrize("bad, kind", [(math.nan, "invalid"), (math.inf, "invalid"), (0.5, "implausible")])
def test_invalid_or_implausible_command_closes_the_valve(bad, kind):
    sel = CommandSelector(["sliding"], "sliding", DT, U_MAX)
    for k in range(4):
        _send(sel, 0, k, [bad if k in (1, 2) else 1e-4, 1e-4, 1e-4, 1e-4])
        assert _apply(sel, k)[0] == (0.0 if k in (1, 2) else 1e-4)
    assert sel.faults == [{"corner": "fr", "kind": kind, "start": 1e-3, "end": 2e-3}]


def test_above_u_max_is_not_a_fault():
    sel = CommandSelector(["sliding"], "sliding", DT, U_MAX)
    _send(sel, 0, 0, [2 * U_MAX] * 4)
    assert _apply(sel, 0) == [2 * U_MAX] * 4 and sel.faults == []   # the valve saturates it


def test_swap_applies_one_set_per_tick_from_the_swap_tick():
    sel = CommandSelector(["sliding", "adaptive"], "sliding", DT, U_MAX)
    for k in range(3):
        _send(sel, 0, k, [1.0e-4] * 4)
        _send(sel, 1, k, [2.0e-4] * 4)
        assert _apply(sel, k) == [1.0e-4] * 4
    assert sel.refusal("adaptive", 3, 0.0) is None
    _send(sel, 0, 3, [1.0e-4] * 4)          # the old set's command of the swap tick comes first
    assert sel.swap("adaptive", 3) is None
    assert sel.missing_corners(3) == [(1, i) for i in range(4)]   # lockstep waits for the new set's
    _send(sel, 1, 3, [2.0e-4] * 4)
    assert sel.missing_corners(3) == []
    event = {"t": 3e-3, "from": "sliding", "to": "adaptive", "tick": 3, "gap_s": 0.0}
    assert sel.apply(3, 0.0) == TickCommands((2.0e-4,) * 4, swap=event)
    _send(sel, 0, 4, [1.0e-4] * 4)
    _send(sel, 1, 4, [2.0e-4] * 4)
    assert sel.apply(4, 0.0) == TickCommands((2.0e-4,) * 4)   # the new set from then on, one event
    assert sel.swaps == [event] and sel.faults == []


def test_swap_refusals_name_the_reason():
    sel = CommandSelector(["sliding", "adaptive"], "sliding", DT, U_MAX, standby_lag=5)
    assert "no controller set 'skyhook'" in sel.refusal("skyhook", 0, 0.0)
    assert "selected already" in sel.refusal("sliding", 0, 0.0)
    assert "has not sent a command" in sel.refusal("adaptive", 0, 0.0)
    _send(sel, 1, 0, [0.0] * 4)
    assert "lags 10 ticks" in sel.refusal("adaptive", 10, 0.0)
    assert sel.lagging_standby(10) == [1]
    sel.lose(1, 0, 10)                     # its fr node is lost: no longer waited for
    assert sel.lagging_standby(10) == []
    assert "lost the node of corner(s) fr" in sel.refusal("adaptive", 10, 0.0)


def test_realtime_holds_the_latest_command_until_it_is_stale():
    sel = CommandSelector(["sliding"], "sliding", DT, U_MAX, realtime=True, stale_time=0.01)
    _send(sel, 0, 0, [1e-4] * 4, now=0.0)
    assert _apply(sel, 1, now=0.005) == [1e-4] * 4      # late, still fresh: held, no fault
    assert _apply(sel, 2, now=0.02) == [0.0] * 4        # stale: passive
    assert {f["kind"] for f in sel.faults} == {"passive"} and sel.missed == [2] * 4


def test_a_standby_that_never_spoke_is_not_waited_for_until_it_does():
    sel = CommandSelector(["sliding", "adaptive"], "sliding", DT, U_MAX, standby_lag=5)
    _send(sel, 0, 0, [1e-4] * 4)
    assert sel.missing_corners(0) == []            # tick 0 does not wait for it (e.g. started unconfigured)
    assert sel.lagging_standby(100) == []          # nor does any later tick
    assert "has not sent a command" in sel.refusal("adaptive", 100, 0.0)
    for i in range(4):                             # activated later: it counts once every corner spoke
        sel.receive(1, i, 100, 2e-4, 0.0, 100)
    assert sel.refusal("adaptive", 100, 0.0) is None
    assert sel.lagging_standby(106) == [1]         # and from then on lockstep waits when it lags


def test_the_graphs_standby_is_waited_for_from_tick_0_and_a_joined_set_only_once_it_spoke():
    sel = CommandSelector(["sliding", "adaptive"], "sliding", DT, U_MAX, standby_lag=5, standby_from_start=True)
    sel.add_set("skyhook")                                        # joined before tick 0 was stepped
    _send(sel, 0, 0, [1e-4] * 4)
    assert sel.missing_corners(0) == [(1, i) for i in range(4)]   # the graph's standby, not skyhook
    _send(sel, 1, 0, [2e-4] * 4)
    assert sel.missing_corners(0) == [] and sel.refusal("adaptive", 5, 0.0) is None
    assert sel.lagging_standby(6) == [1]                          # waited for from then on
    assert sel.missing_corners(1) == [(0, i) for i in range(4)]   # later ticks wait for the selected set only
    lost = CommandSelector(["sliding", "adaptive"], "sliding", DT, U_MAX, standby_from_start=True)
    lost.lose(1, 2, 0)                                            # its rl node is lost: no longer waited for
    assert lost.missing_corners(0) == [(0, i) for i in range(4)] + [(1, i) for i in range(4) if i != 2]


@pytest.mark.parametrize("realtime", [False, True])
def test_without_standby_from_start_or_in_real_time_tick_0_does_not_wait_for_a_standby(realtime):
    sel = CommandSelector(["sliding", "adaptive"], "sliding", DT, U_MAX, realtime=realtime,
                          standby_from_start=realtime)
    _send(sel, 0, 0, [1e-4] * 4)
    assert sel.missing_corners(0) == []


def _two_sets_at_tick(k, standby_speaks=True):
    sel = CommandSelector(["sliding", "adaptive"], "sliding", DT, U_MAX)
    _send(sel, 0, k, [1e-4] * 4)
    if standby_speaks:
        _send(sel, 1, k, [2e-4] * 4)
    return sel


def test_a_scheduled_swap_at_tick_0_waits_for_the_new_sets_commands_and_applies():
    sel = CommandSelector(["sliding", "adaptive"], "sliding", DT, U_MAX)
    sel.swap("adaptive", 0, scheduled=True)
    assert sel.missing_corners(0) == [(j, i) for j in (0, 1) for i in range(4)]   # both sets, until applied
    _send(sel, 0, 0, [1e-4] * 4)
    _send(sel, 1, 0, [2e-4] * 4)
    assert sel.missing_corners(0) == []
    assert _apply(sel, 0) == [2e-4] * 4
    assert sel.swaps == [{"t": 0.0, "from": "sliding", "to": "adaptive", "tick": 0, "gap_s": 0.0}]
    assert sel.refusals == [] and sel.pending is None


def test_a_refused_scheduled_swap_is_kept_with_its_reason_and_the_old_set_applies():
    sel = _two_sets_at_tick(0, standby_speaks=False)
    assert sel.swap("adaptive", 0, scheduled=True) is None        # checked when its tick is applied
    assert sel.missing_corners(0) == [(1, i) for i in range(4)]   # lockstep waits for it (up to the timeout)
    refusal = {"t": 0.0, "tick": 0, "to": "adaptive", "reason": "controller set 'adaptive' has not sent a command "
                                                                  "for every corner yet (are its nodes active?)"}
    assert sel.apply(0, 0.0) == TickCommands((1e-4,) * 4, refusals=(refusal,))
    assert sel.selected_name == "sliding" and sel.swaps == [] and sel.refusals == [refusal]
    assert sel.missing_corners(1) == [(0, i) for i in range(4)]   # no longer waited for


def test_a_second_swap_while_one_is_pending_is_refused():
    sel = CommandSelector(["sliding", "adaptive", "skyhook"], "sliding", DT, U_MAX)
    for j in range(3):
        _send(sel, j, 3, [1e-4 * (j + 1)] * 4)
    assert sel.refusal("adaptive", 3, 0.0) is None
    sel.swap("adaptive", 3)                                  # asked for at run time: checked above
    assert sel.refusal("skyhook", 3, 0.0) == "a swap to 'adaptive' is pending at tick 3"
    refusal = sel.swap("skyhook", 3, scheduled=True)         # the schedule's own swap at the same tick
    assert refusal == {"t": 3e-3, "tick": 3, "to": "skyhook", "reason": "a swap to 'adaptive' is pending at tick 3"}
    assert sel.refusals == [refusal]
    assert _apply(sel, 3) == [2e-4] * 4
    assert sel.swaps == [{"t": 3e-3, "from": "sliding", "to": "adaptive", "tick": 3, "gap_s": 0.0}]
    assert sel.refusal("skyhook", 4, 0.0) is None            # applied: the next swap may be asked for


@pytest.mark.parametrize("text", ["inf:adaptive", "nan:adaptive", "-1:adaptive", "x:adaptive", "1.0:", "1.0"])
def test_a_bad_swap_is_refused_naming_it(text):
    with pytest.raises(ValueError, match="expected T:SET with a finite T >= 0"):
        parse_swap(text)


def test_swap_ticks_orders_the_schedule_and_refuses_what_would_never_apply():
    sets, n = ["sliding", "adaptive"], 1000
    assert parse_swaps(" 0.6:adaptive; 0:sliding ;") == [(0.6, "adaptive"), (0.0, "sliding")]
    assert swap_ticks([(0.6, "adaptive"), (0.0, "sliding")], sets, DT, n) == [(0, "sliding"), (600, "adaptive")]
    assert swap_ticks([(0.9994, "adaptive")], sets, DT, n) == [(999, "adaptive")]
    with pytest.raises(ValueError, match="before the end of the run"):
        swap_ticks([(1.0, "adaptive")], sets, DT, n)
    with pytest.raises(ValueError, match="no controller set 'skyhook'"):
        swap_ticks([(0.5, "skyhook")], sets, DT, n)
    with pytest.raises(ValueError, match="one swap per tick"):
        swap_ticks([(0.5, "adaptive"), (0.5002, "sliding")], sets, DT, n)
