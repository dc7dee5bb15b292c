"""The strut controller's body-back rule, without ROS (`tick_inputs.BodyPresence` with the
`TickPairs` the node pairs its inputs with, driven as `nodes/strut_controller.py` drives them):
ticks wait for the body controller's requested force until it is lost, go without it then, and
follow it again from a request of a tick it cannot have computed before it was lost."""

from suspension_ros.tick_inputs import BodyPresence, TickPairs


def ticks(events):
    """[(tick, its request or None)] in the order the node computes them, for `events`
    [("state" | "request", tick) | ("lost", None)] in the order they come."""
    pairs, body, state_tick, out = TickPairs(), BodyPresence(), -1, []
    for kind, k in events:
        if kind == "state":
            state_tick = max(state_tick, k)
            pairs.put(k, 0, f"state {k}")
        elif kind == "request":
            body.request(k)
            pairs.put(k, 1, f"request {k}")
        else:
            body.lost(state_tick, pairs.released)
        out += [(k, request) for k, _, request in pairs.complete(without_second=not body.waited_for)]
    return out


def both(k):
    return [("state", k), ("request", k)]


def test_a_tick_waits_for_its_request_until_the_body_is_lost():
    assert ticks(both(0) + [("state", 1)]) == [(0, "request 0")]                  # tick 1 waits
    assert ticks(both(0) + [("state", 1), ("lost", None)]) == [(0, "request 0"), (1, None)]


def test_a_request_the_lost_body_may_have_computed_does_not_bring_it_back():
    # lost while the strut state of tick 2 is in: a request of tick 2 may still come from it
    events = both(0) + both(1) + [("state", 2), ("lost", None), ("request", 2), ("state", 3), ("state", 4)]
    assert ticks(events) == [(0, "request 0"), (1, "request 1"), (2, None), (3, None), (4, None)]


def test_a_request_of_a_later_tick_brings_it_back_and_ticks_wait_again():
    events = both(0) + [("state", 1), ("lost", None), ("state", 2), ("request", 3), ("state", 3), ("state", 4)]
    # tick 3 follows the request again; tick 4 waits for its own (the body is waited for)
    assert ticks(events) == [(0, "request 0"), (1, None), (2, None), (3, "request 3")]
    assert ticks(events + [("request", 4)])[-1] == (4, "request 4")


def test_the_tick_after_the_last_computed_counts_as_seen_before_the_loss():
    # ticks 0, 1 computed: the plant may have published the state of tick 2 (after this node's
    # command of tick 1) to the body before it died, so a request of 2 is no proof it is back
    body = BodyPresence()
    assert body.lost(state_tick=1, released=1) and body.gone == 2
    assert not body.lost(state_tick=5, released=4)       # lost once: the first evidence counts
    body.request(2)
    assert not body.waited_for
    body.request(3)
    assert body.waited_for and body.gone is None
