"""suspension_ros.cdr: the bytes a message is in a bag are the bytes a DDS subscriber receives.

The reference is DDS itself: each message is published through rclpy (Fast DDS) and taken by a raw
subscription, and `cdr.serialize` must give those bytes exactly, for every message type of the
graph and for types with the layouts the graph's do not have (booleans, bytes, 1-, 2- and 4-byte
integers, fixed arrays, nested sequences, empty messages, strings of every length modulo 4)."""

import numpy as np
import pytest

pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import BatteryState, Image, JointState, NavSatFix  # noqa: E402
from std_msgs.msg import Bool, ByteMultiArray, Empty, Header, Int8MultiArray  # noqa: E402

from support import received_over_dds  # noqa: E402
from suspension_ros import topics as T  # noqa: E402
from suspension_ros.cdr import serialize  # noqa: E402

pytestmark = pytest.mark.graph


def _graph_messages():
    """One message of each builder of the graph, from outputs that differ entry by entry."""
    m = T.Messages(T.period_ns(1000))
    y = np.arange(60, dtype=float) * 0.37 - 3.0
    diag = DiagnosticArray(status=[DiagnosticStatus(level=b"\x02", name="/plant", message="running",
                                                    hardware_id="suspension_sil",
                                                    values=[KeyValue(key="published", value='{"/road": 3}')])])
    return [m.odometry(y, 3), m.accel(y, 4), m.strut_state(y, 1, 5), m.plant_corners(y, 6), m.clock(7),
            m.road([0.01, -0.02, 0.03, 0.0], 8), m.requested_force(1.5e3, -2.0, 9), m.valve_command(3e-5, 10),
            Header(frame_id=""), diag]


def _other_layouts():
    strings = [JointState(header=Header(frame_id="x" * n), velocity=[float(n)]) for n in range(4)]
    return strings + [
        JointState(header=Header(frame_id="abcde"), name=[], position=[], velocity=[2.0]),  # empty before 8-aligned
        Empty(), Bool(data=True), ByteMultiArray(data=[b"\x01", b"\xff", b"\x00"]), Int8MultiArray(data=[-1, 2, -3]),
        BatteryState(voltage=12.5, present=True, cell_voltage=[3.1, 3.2, 3.3], location="bay", serial_number="s1"),
        NavSatFix(latitude=48.1, longitude=11.5, position_covariance=np.arange(9, dtype=float)),
        Image(height=2, width=3, encoding="rgb8", step=9, data=list(range(18))),
        DiagnosticArray(status=[DiagnosticStatus(name="a" * k, values=[KeyValue(key="k" * k, value="v")])
                                for k in range(1, 6)]),
    ]


def test_every_message_is_the_cdr_a_dds_subscriber_receives(ros_domain):
    messages = _graph_messages() + _other_layouts()
    for msg, wire in zip(messages, received_over_dds(messages, ros_domain())):
        assert serialize(msg) == wire, type(msg).__name__


def test_rclpy_serialize_message_is_not_what_dds_sends():
    """Why the graph does not use it: its buffer is the size estimate, not the message (what made
    a composed bag unreadable to an independent reader)."""
    valve = T.Messages(T.period_ns(1000)).valve_command(3e-5, 10)
    assert len(serialize_message(valve)) > len(serialize(valve)) == 56
