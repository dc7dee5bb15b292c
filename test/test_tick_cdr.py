"""suspension_ros.tick_cdr: the per-tick messages built as bytes are the bytes a DDS subscriber
receives for the message `topics.Messages` builds from the same values, and its readers give what
the `topics` readers give of the message object, for the graph's own messages and for any other
valid CDR of the type (a user's node).

References: DDS delivery of the rclpy message (a raw subscription), and rclpy's
deserialize_message of the bytes read."""

import math
import struct

import numpy as np
import pytest

pytest.importorskip("rclpy")

from geometry_msgs.msg import AccelStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from support import received_over_dds  # noqa: E402
from suspension_ros import topics as T  # noqa: E402
from suspension_ros.cdr import serialize  # noqa: E402
from suspension_ros.tick_cdr import TickCdr  # noqa: E402

DT_NS = T.period_ns(1000)
#: (builder, the `topics` reader of the message object, tick_cdr reader kind)
KINDS = {"odometry": (T.odom_values, "odometry"), "accel": (T.accel_core, "accel"),
         "strut_state": (T.strut_values, "strut_state"), "plant_corners": (None, None), "clock": (None, "clock"),
         "road": (T.road_values, "road"), "requested_force": (T.requested_values, "requested_force"),
         "valve_command": (T.valve_flow, "valve_command")}


def _outputs(rng, special):
    """An output vector whose entries differ, with NaN, -0.0, extremes and both signs in it."""
    y = rng.normal(size=60) * 10.0 ** rng.integers(-6, 6, size=60)
    if special:
        y[::7], y[1::7], y[2::7], y[3::7] = math.nan, -0.0, -1.7e308, 5e-324
        y[4::7] = -np.abs(y[4::7])
    return y


def _arguments(kind, y, k):
    """The arguments of builder `kind` (values from y) at tick k."""
    return {"odometry": (y, k), "accel": (y, k), "strut_state": (y, k % 4, k), "plant_corners": (y, k),
            "clock": (k,), "road": (y[5:9], k), "requested_force": (y[10], y[11], k),
            "valve_command": (y[12], k)}[kind]


def _cases(n=6):
    rng = np.random.default_rng(14)
    ticks = [0, 1, 999, 1000, 123_456_789, 2 ** 31 - 1]  # sec 0, a whole second, a sec of 31 bits
    return [(kind, _arguments(kind, _outputs(rng, special=i % 2 == 0), ticks[i % len(ticks)]))
            for kind in KINDS for i in range(n)]


def _same(a, b):
    """Equal to the bit (NaN, -0.0), whatever the container (tuple, array, float)."""
    return np.asarray(a, dtype=float).tobytes() == np.asarray(b, dtype=float).tobytes()


def test_every_per_tick_message_is_the_cdr_a_dds_subscriber_receives(ros_domain):
    messages, cdr = T.Messages(DT_NS), TickCdr(DT_NS)
    cases = _cases(n=2)
    wire = received_over_dds([getattr(messages, kind)(*args) for kind, args in cases], ros_domain())
    for (kind, args), sent in zip(cases, wire):
        assert getattr(cdr, kind)(*args) == sent, kind


def test_every_per_tick_message_is_what_cdr_serialize_gives_of_its_object():
    messages, cdr = T.Messages(DT_NS), TickCdr(DT_NS)
    for kind, args in _cases(n=40):
        assert getattr(cdr, kind)(*args) == serialize(getattr(messages, kind)(*args)), (kind, args[-1])


def test_the_readers_give_what_the_topics_readers_give_of_the_message():
    messages, cdr = T.Messages(DT_NS), TickCdr(DT_NS)
    for kind, args in _cases(n=20):
        read_object, reader = KINDS[kind]
        if reader is None:
            continue
        data = getattr(cdr, kind)(*args)
        msg = deserialize_message(data, type(getattr(messages, kind)(*args)))
        got = cdr.reader(reader)(data)
        assert cdr.layouts[reader].unpack(data) is not None  # ours take the fast path
        if kind == "clock":
            assert got == T.stamp_tick(msg.clock, DT_NS) == args[-1]
            continue
        assert got[0] == T.stamp_tick(msg.header.stamp, DT_NS) == args[-1]
        assert _same(got[1], read_object(msg)), kind


def _joint(**fields):
    msg = JointState(**fields)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 3, 7_000_000  # tick 3007
    return msg


def _big_endian_valve(flow):
    """A valve command as a big-endian CDR writer sends it: stamp 3 s 7 ms, name [valve], velocity [flow]."""
    body = struct.pack(">iI", 3, 7_000_000) + struct.pack(">I", 1) + b"\0\0\0\0" + struct.pack(">I", 1)
    body += struct.pack(">I", 6) + b"valve\0\0\0" + struct.pack(">II", 0, 1) + struct.pack(">d", flow)
    return b"\x00\x00\x00\x00" + body + struct.pack(">I", 0)


FOREIGN = {  # reader kind: messages of the type our nodes never send, each a valid CDR of it
    "valve_command": [serialize(_joint(name=["valvf"], velocity=[2.5])),  # the size of ours, another name
                      # the size of ours too, with 4.0 where ours has its flow
                      serialize(_joint(name=[], velocity=[2.5, 4.0])),
                      serialize(_joint(header=Header(frame_id="v"), name=[], velocity=[2.5])),
                      serialize(_joint(name=["valve"], position=[9.0], velocity=[2.5], effort=[9.0])),
                      serialize(_joint(name=["valve", "spare"], velocity=[2.5, -1.0])),
                      serialize_message(_joint(name=["valve"], velocity=[2.5])),  # rclpy's tail after the message
                      _big_endian_valve(2.5)],
    "requested_force": [serialize(_joint(name=["strut"], effort=[-4.0], velocity=[2.5])),  # ours: fast path
                        serialize(_joint(header=Header(frame_id="base_link"), name=["strut"], effort=[-4.0],
                                         velocity=[2.5]))],
    "road": [serialize(_joint(name=["fr", "fl", "rl", "rrr"], position=[1.0, 2.0, 3.0, 2.5])),
             serialize(_joint(name=["fr", "fl", "rl", "rr"], position=[1.0, 2.0, 3.0, 2.5], velocity=[0.0] * 4))],
    "strut_state": [serialize(_joint(name=["piston", "cylinder", "accumulator"], position=[1.0, 2.0, 3.0],
                                     velocity=[2.5], effort=[4.0]))],
}


def test_a_message_of_another_layout_is_read_as_deserialize_message_reads_it():
    cdr = TickCdr(DT_NS)
    for kind, datas in FOREIGN.items():
        read, read_object = cdr.reader(kind), KINDS[kind][0]
        for data in datas:
            msg = deserialize_message(data, JointState)
            k, values = read(data)
            assert k == T.stamp_tick(msg.header.stamp, DT_NS) == 3007, kind
            assert _same(values, read_object(msg)), (kind, msg)
    read = cdr.reader("valve_command")
    assert [read(d)[1] for d in FOREIGN["valve_command"]] == [2.5] * len(FOREIGN["valve_command"])  # independent


def test_other_odometry_accel_and_clock_encodings_are_read_as_deserialize_message_reads_them():
    cdr = TickCdr(DT_NS)
    odom = Odometry()
    odom.header.stamp.sec, odom.header.frame_id, odom.child_frame_id = 2, "map", "imu"
    odom.pose.pose.position.z, odom.pose.pose.orientation.w, odom.twist.twist.angular.y = 0.1, 1.0, 0.5
    odom.pose.covariance = np.arange(36, dtype=float)
    theirs = Odometry(header=Header(frame_id="odom"), child_frame_id="base_link")  # ours, with a covariance
    theirs.pose.pose.orientation.w, theirs.twist.twist.linear.z, theirs.twist.covariance[3] = 1.0, -0.25, 7.0
    accel = AccelStamped(header=Header(frame_id="imu_link"))
    accel.header.stamp.nanosec, accel.accel.linear.z, accel.accel.angular.y = 5_000_000, 9.81, -0.5
    for kind, msg, read_object in [("odometry", odom, T.odom_values), ("odometry", theirs, T.odom_values),
                                   ("accel", accel, T.accel_core)]:
        for data in (serialize(msg), serialize_message(msg)):
            k, values = cdr.reader(kind)(data)
            assert k == T.stamp_tick(msg.header.stamp, DT_NS)
            assert _same(values, read_object(msg)), kind
    assert cdr.reader("odometry")(serialize(theirs))[1][3] == -0.25  # heave rate, independent
    assert cdr.reader("accel")(serialize(accel)) == (5, (9.81, 0.0, 0.5))  # pitch sign: core front up
    read_clock = cdr.reader("clock")
    assert read_clock(serialize_message(Clock(clock=Header().stamp))) == 0
    assert read_clock(b"\x00\x00\x00\x00" + struct.pack(">iI", 5, 7_000_000)) == 5007  # big endian
