"""A controller node's inputs per tick, plain Python (no ROS): the pairing of its two inputs
(`TickPairs`) and, for a strut controller, whether its ticks wait for the body controller's
requested force (`BodyPresence`)."""


class TickPairs:
    """A controller node's two inputs per tick (e.g. odometry and acceleration), held until the
    tick has both (or only the first, when the second is not `needed`), released in tick order.
    A tick released is done: an input for it or an older tick that comes later is refused."""

    def __init__(self, needed=True):
        self.needed = needed
        self.pending = {}
        self.released = -1

    def put(self, tick, slot, msg):
        """Hold `msg` as input `slot` of `tick`; False if that tick was released already."""
        if tick <= self.released:
            return False
        self.pending.setdefault(tick, [None, None])[slot] = msg
        return True

    def complete(self, without_second=False):
        """(tick, first, second) of every complete tick, oldest first, each once (with
        `without_second`, ticks that have their first input only too, second None)."""
        for k in sorted(self.pending):
            first, second = self.pending[k]
            if first is None or (self.needed and second is None and not without_second):
                continue
            for old in [t for t in self.pending if t <= k]:
                del self.pending[old]
            self.released = k
            yield k, first, second

    def clear(self):
        self.pending.clear()


class BodyPresence:
    """Whether a strut controller's ticks wait for its body controller's requested force.

    A tick waits for its request however long it takes, until there is evidence that the body
    controller is lost (`lost`: the launcher's /lost_nodes); ticks then go without it (the static
    force). It is back, and ticks wait for it again, with a request of a tick it cannot have
    computed before it was lost (`request`): later than `gone`, the latest tick whose strut state
    it may have had then, the latest one received or the tick after the last one computed (the
    plant publishes tick k + 1 only after this node's command of tick k)."""

    def __init__(self):
        self.gone = None  # lost: the latest tick a request of it may still come for

    @property
    def waited_for(self):
        """Ticks wait for its request."""
        return self.gone is None

    def lost(self, state_tick, released):
        """Evidence that it is lost, when the latest strut state received is of `state_tick` and the
        latest tick computed `released`; False if it was lost already."""
        if self.gone is not None:
            return False
        self.gone = max(state_tick, released + 1)
        return True

    def request(self, k):
        """A requested force of tick k came: back if it cannot have been computed before the loss."""
        if self.gone is not None and k > self.gone:
            self.gone = None
