"""The plant's command selection and watchdog (suspension_plant.command_selector), no ROS."""

import math

import numpy as np
import pytest

from suspension_plant.command_selector import CommandSelector

DT, U_MAX = 1e-3, 1e-3


def _send(sel, j, k, flows, now=0.0):
    for i, f in enumerate(flows):
        sel.receive(j, i, k, f, now, k)


def _apply(sel, k, now=0.0):
    u = np.zeros((1, 4))
    sel.apply(k, now, u)
    return u[0].copy()


def test_missing_command_is_held_then_passive_and_comes_back():
    sel = CommandSelector(["sliding"], "sliding", DT, U_MAX, missing_ticks_passive=2)
    _send(sel, 0, 0, [1e-4, 2e-4, 3e-4, 4e-4])
    assert list(_apply(sel, 0)) == [1e-4, 2e-4, 3e-4, 4e-4]
    for k in (1, 2, 3, 4):
        _send(sel, 0, k, [1e-4, 2e-4, 3e-4])  # corner rr is silent
        assert sel.missing_corners(k) == ([(0, 3)] if k <= 3 else [])  # passive from tick 3: not waited for
        assert _apply(sel, k)[3] == (4e-4 if k <= 2 else 0.0)
    _send(sel, 0, 5, [1e-4, 2e-4, 3e-4, 5e-4])
    assert _apply(sel, 5)[3] == 5e-4
    assert [(f["kind"], f["start"], f["end"]) for f in sel.faults] == [("held", 1e-3, 2e-3), ("passive", 3e-3, 4e-3)]


@pytest.mark.parametrize("bad, kind", [(math.nan, "invalid"), (math.inf, "invalid"), (0.5, "implausible")])
def test_invalid_or_implausible_command_closes_the_valve(bad, kind):
    sel = CommandSelector(["sliding"], "sliding", DT, U_MAX)
    for k in range(4):
        _send(sel, 0, k, [bad if k in (1, 2) else 1e-4, 1e-4, 1e-4, 1e-4])
        u = _apply(sel, k)
        assert u[0] == (0.0 if k in (1, 2) else 1e-4)
    assert sel.faults == [{"corner": "fr", "kind": kind, "start": 1e-3, "end": 2e-3}]


def test_above_u_max_is_not_a_fault():
    sel = CommandSelector(["sliding"], "sliding", DT, U_MAX)
    _send(sel, 0, 0, [2 * U_MAX] * 4)
    assert list(_apply(sel, 0)) == [2 * U_MAX] * 4 and sel.faults == []   # the valve saturates it


def test_swap_applies_one_set_per_tick_from_the_swap_tick():
    sel = CommandSelector(["sliding", "adaptive"], "sliding", DT, U_MAX)
    for k in range(3):
        _send(sel, 0, k, [1.0e-4] * 4)
        _send(sel, 1, k, [2.0e-4] * 4)
        assert list(_apply(sel, k)) == [1.0e-4] * 4
    assert sel.refusal("adaptive", 3, 0.0) is None
    _send(sel, 0, 3, [1.0e-4] * 4)          # the old set's command of the swap tick comes first
    sel.swap("adaptive", 3)
    assert sel.missing_corners(3) == [(1, i) for i in range(4)]   # lockstep waits for the new set's
    _send(sel, 1, 3, [2.0e-4] * 4)
    assert sel.missing_corners(3) == []
    assert list(_apply(sel, 3)) == [2.0e-4] * 4
    assert sel.applied_swap == {"t": 3e-3, "from": "sliding", "to": "adaptive", "tick": 3, "gap_s": 0.0}
    assert sel.swaps == [sel.applied_swap] and sel.faults == []


def test_swap_refusals_name_the_reason():
    sel = CommandSelector(["sliding", "adaptive"], "sliding", DT, U_MAX, standby_lag=5)
    assert "no controller set 'skyhook'" in sel.refusal("skyhook", 0, 0.0)
    assert "selected already" in sel.refusal("sliding", 0, 0.0)
    assert "has not sent a command" in sel.refusal("adaptive", 0, 0.0)
    _send(sel, 1, 0, [0.0] * 4)
    assert "lags 10 ticks" in sel.refusal("adaptive", 10, 0.0)
    assert sel.lagging_standby(10) == [1]
    sel.give_up([1])
    assert sel.lagging_standby(10) == []


def test_realtime_holds_the_latest_command_until_it_is_stale():
    sel = CommandSelector(["sliding"], "sliding", DT, U_MAX, realtime=True, stale_time=0.01)
    _send(sel, 0, 0, [1e-4] * 4, now=0.0)
    assert list(_apply(sel, 1, now=0.005)) == [1e-4] * 4      # late, still fresh: held, no fault
    assert list(_apply(sel, 2, now=0.02)) == [0.0] * 4        # stale: passive
    assert {f["kind"] for f in sel.faults} == {"passive"} and sel.missed == [2] * 4
