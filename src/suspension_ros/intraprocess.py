"""In-process delivery between the nodes of one composed process: what rclcpp calls intra-process
communication, which rclpy does not have.

Through rclpy every message costs a serialisation, a trip through the DDS stack and a wake-up of
the executor per subscriber: tens of microseconds, about 40 times per control tick. In the
composed process, a topic that one of the process's own nodes publishes (`local_topics`) goes to
the process's subscribers directly instead. What a raw subscriber gets is CDR bytes, what another
gets a message object: a publisher of bytes (the graph's per-tick messages, `tick_cdr`, which
every node of the graph subscribes raw) hands its bytes on and decodes them only for an object
subscriber; a publisher of an object hands it on and serialises it once, by `cdr.serialize` (the
bytes DDS delivers, which rclpy's serialize_message does not give), only for a raw one. DDS carries
it as well only while a subscriber outside the process listens, so a foreign tool still sees the
graph.

Order and re-entrancy. Publishing only queues the deliveries; the process's spin loop runs the
queue between two executor callbacks (`drain`, at most 10 ms at a time so timers, services and
shutdown are served in between). So a callback always runs to its end before any
callback its messages cause (the plant publishes a whole tick before a controller reacts), and
everything runs in the order it was published: deterministic.

Contract (as rclcpp's unique_ptr publish): a published message is not mutated afterwards, since
its subscribers may read it later. The graph's message builders (`topics.Messages`) build a new
message every time (bytes, `tick_cdr`, cannot change).

Limit: a subscription to a local topic is not a DDS subscription, so a publisher OUTSIDE the
process on that topic is not heard (run such graphs multi-process).
"""

import time
from collections import deque

from .cdr import serialize


class IntraProcess:
    """The delivery queue and the subscriptions of one process's local topics."""

    def __init__(self, local_topics):
        self.local_topics = frozenset(local_topics)
        self._subscribers = {}  # topic -> ([raw subscriptions], [object subscriptions])
        self._queue = deque()

    def _of(self, topic):
        return self._subscribers.get(topic, ((), ()))

    def subscribe(self, topic, msg_type, callback, raw):
        sub = IntraSubscription(self, topic, msg_type, callback, raw)
        self._subscribers.setdefault(topic, ([], []))[0 if raw else 1].append(sub)
        return sub

    def unsubscribe(self, sub):
        subs = self._of(sub.topic_name)[0 if sub.raw else 1]
        if sub in subs:
            subs.remove(sub)

    def subscriber_count(self, topic):
        raw, objects = self._of(topic)
        return len(raw) + len(objects)

    def wants_bytes(self, topic):
        return bool(self._of(topic)[0])

    def wants_objects(self, topic):
        return bool(self._of(topic)[1])

    def deliver(self, topic, msg, data):
        """Queue `data` for every raw subscriber of `topic` and `msg` for every other one."""
        raw, objects = self._of(topic)
        queue = self._queue
        for sub in raw:
            queue.append((sub.callback, data))
        for sub in objects:
            queue.append((sub.callback, msg))

    def pending(self):
        return bool(self._queue)

    def drain(self, budget_s):
        """Run the queued deliveries, and those they cause, until none is left or `budget_s` [s]
        of wall time is spent: in lockstep one drain could run the whole graph for the whole run,
        and the executor must get its turn in between (the recorder's flush timer, services such
        as the swap's set_parameters, shutdown on SIGINT)."""
        queue = self._queue
        deadline = time.monotonic() + budget_s
        try:
            while queue:
                callback, arg = queue.popleft()
                callback(arg)
                if time.monotonic() > deadline:
                    return
        except BaseException:
            queue.clear()  # the process is ending: drop what the failed callback left
            raise


class IntraSubscription:
    """A subscription served by `IntraProcess` (stands in for rclpy's Subscription)."""

    def __init__(self, bus, topic, msg_type, callback, raw):
        self.bus, self.topic_name, self.msg_type, self.callback, self.raw = bus, topic, msg_type, callback, raw

    def destroy(self):
        self.bus.unsubscribe(self)


class IntraPublisher:
    """A publisher of a local topic: in-process subscribers get the message from `IntraProcess`,
    DDS gets it only when someone outside listens. Anything else is the wrapped rclpy publisher's."""

    def __init__(self, bus, publisher, topic, msg_type):
        from rclpy.serialization import deserialize_message
        self._bus, self._pub, self.topic_name, self.msg_type = bus, publisher, topic, msg_type
        self._serialize, self._deserialize = serialize, deserialize_message

    def publish(self, msg):
        if not getattr(self._pub, "is_activated", True):
            return  # an inactive lifecycle publisher drops, as rclpy's does
        bus, topic = self._bus, self.topic_name
        if isinstance(msg, bytes):
            data = msg
            if bus.wants_objects(topic):
                msg = self._deserialize(data, self.msg_type)
        else:
            data = self._serialize(msg) if bus.wants_bytes(topic) else None
        if self._pub.get_subscription_count():
            self._pub.publish(data if data is not None else msg)
        bus.deliver(topic, msg, data)

    def get_subscription_count(self):
        return self._pub.get_subscription_count() + self._bus.subscriber_count(self.topic_name)

    def __getattr__(self, name):
        return getattr(self._pub, name)


_BUS = None


def use(local_topics):
    """Serve `local_topics` in process from now on (the composed process calls it before it builds
    its nodes)."""
    global _BUS
    _BUS = IntraProcess(local_topics)
    return _BUS


#: wall time one drain may take before the executor gets its turn [s]
DRAIN_BUDGET_S = 0.01


def pending():
    """True while the process has queued in-process deliveries."""
    return _BUS is not None and _BUS.pending()


def drain():
    """Run the process's queued in-process deliveries for up to DRAIN_BUDGET_S (none when it has no
    IntraProcess)."""
    if _BUS is not None:
        _BUS.drain(DRAIN_BUDGET_S)


def bus_for(topic):
    """The process's IntraProcess if it serves `topic` (a resolved name), else None."""
    return _BUS if _BUS is not None and topic in _BUS.local_topics else None
