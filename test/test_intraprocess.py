"""In-process delivery of the composed graph (suspension_ros.intraprocess), without DDS: a stand-in
for rclpy's publisher records what would have gone out on the wire."""

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from suspension_ros.intraprocess import IntraProcess, IntraPublisher


class WirePublisher:
    """What IntraPublisher needs of an rclpy publisher; `outside` DDS subscribers listen."""

    def __init__(self, outside=0, is_activated=True):
        self.outside, self.is_activated, self.sent = outside, is_activated, []

    def get_subscription_count(self):
        return self.outside

    def publish(self, msg):
        self.sent.append(msg)


def _joint(value):
    return JointState(name=["valve"], velocity=[value])


def _one_topic(**wire):
    """(bus, wire publisher, in-process publisher) of topic /a."""
    bus, out = IntraProcess({"/a"}), WirePublisher(**wire)
    return bus, out, IntraPublisher(bus, out, "/a", JointState)


def test_a_callback_runs_to_its_end_before_the_callbacks_its_messages_cause():
    bus = IntraProcess({"/a", "/b"})
    pub_a, pub_b = IntraPublisher(bus, WirePublisher(), "/a", JointState), IntraPublisher(bus, WirePublisher(), "/b", JointState)
    events = []

    def relay(msg):
        events.append(("relay in", msg.velocity[0]))
        pub_b.publish(_joint(msg.velocity[0] * 10))
        events.append(("relay out", msg.velocity[0]))

    bus.subscribe("/a", JointState, relay, raw=False)
    bus.subscribe("/b", JointState, lambda msg: events.append(("sink", msg.velocity[0])), raw=False)
    pub_a.publish(_joint(1.0))
    pub_a.publish(_joint(2.0))
    assert events == []  # publishing only queues
    bus.drain(60.0)
    assert events == [("relay in", 1.0), ("relay out", 1.0), ("relay in", 2.0), ("relay out", 2.0),
                      ("sink", 10.0), ("sink", 20.0)]


def test_raw_subscribers_get_the_cdr_bytes_and_objects_go_to_the_others_unserialised():
    bus, wire, pub = _one_topic()
    got_raw, got_obj = [], []
    bus.subscribe("/a", JointState, got_raw.append, raw=True)
    bus.subscribe("/a", JointState, got_obj.append, raw=False)
    msg = _joint(3.5)
    pub.publish(msg)
    bus.drain(60.0)
    assert got_obj == [msg] and got_obj[0] is msg
    # the 56 bytes a DDS subscriber receives (encapsulation, stamp, frame_id "", name ["valve"], position [],
    # velocity [3.5], effort [], padding zero), not serialize_message's 68 with a tail of leftover memory
    assert got_raw[0] == bytes.fromhex("00010000" "0000000000000000" "0100000000000000" "01000000" "06000000"
                                       "76616c7665000000" "00000000" "01000000" "0000000000000c40" "00000000")
    assert deserialize_message(got_raw[0], JointState) == msg
    assert wire.sent == []  # nobody outside the process: nothing on DDS
    assert pub.get_subscription_count() == 2


def test_bytes_published_reach_object_subscribers_decoded_and_outside_subscribers_as_sent():
    bus, wire, pub = _one_topic(outside=1)
    got = []
    bus.subscribe("/a", JointState, got.append, raw=False)
    data = serialize_message(_joint(-1.25))
    pub.publish(data)
    bus.drain(60.0)
    assert got == [_joint(-1.25)]
    assert wire.sent == [data]


def test_an_inactive_lifecycle_publisher_drops():
    bus, _, pub = _one_topic(outside=1, is_activated=False)
    got = []
    bus.subscribe("/a", JointState, got.append, raw=False)
    pub.publish(_joint(1.0))
    bus.drain(60.0)
    assert got == []


def test_a_failing_callback_propagates_and_leaves_nothing_queued():
    bus, _, pub = _one_topic()
    got = []

    def fail(_msg):
        raise SystemExit("plant: p_c <= 0")

    bus.subscribe("/a", JointState, fail, raw=False)
    bus.subscribe("/a", JointState, got.append, raw=False)
    pub.publish(_joint(1.0))
    with pytest.raises(SystemExit, match="p_c"):
        bus.drain(60.0)
    bus.drain(60.0)
    assert got == []


def test_an_unsubscribed_callback_gets_nothing_more():
    bus, _, pub = _one_topic()
    got = []
    sub = bus.subscribe("/a", JointState, got.append, raw=False)
    pub.publish(_joint(1.0))
    bus.drain(60.0)
    sub.destroy()
    pub.publish(_joint(2.0))
    bus.drain(60.0)
    assert [m.velocity[0] for m in got] == [1.0]


def test_a_drain_gives_the_executor_its_turn_when_its_budget_is_spent():
    bus, _, pub = _one_topic()
    got = []

    def echo(msg):  # a chain that never ends by itself, as a lockstep graph
        got.append(msg.velocity[0])
        pub.publish(_joint(msg.velocity[0] + 1))

    bus.subscribe("/a", JointState, echo, raw=False)
    pub.publish(_joint(0.0))
    bus.drain(0.02)
    assert bus.pending() and len(got) > 1
    n = len(got)
    bus.drain(0.02)
    assert got[n] == n  # it goes on where it stopped, in order


def test_bytes_published_reach_raw_subscribers_as_they_are_and_nothing_is_decoded():
    bus, wire, pub = _one_topic()
    pub._deserialize = None  # the graph's nodes subscribe raw: decoding here would be a waste (and fail)
    got = []
    bus.subscribe("/a", JointState, got.append, raw=True)
    bus.subscribe("/a", JointState, got.append, raw=True)
    data = serialize_message(_joint(0.5))
    pub.publish(data)
    bus.drain(60.0)
    assert got[0] is data and got[1] is data
    assert wire.sent == []
