"""The graph's per-tick messages as CDR bytes, built and read without rclpy message objects.

Why. Per control tick the graph exchanges 18 per-tick messages (36 deliveries). Through rclpy
each one cost a message object (the constructor and field setters, 7-11 us), its serialisation
(5-17 us) and, at every subscriber but the recorder, a deserialisation (17 us, an Odometry 69 us);
composed, serialize_message alone was 19 % of the process's time. Here a message is one
`struct.pack` of its stamp and doubles between precomputed constant bytes (encapsulation, header
frame_id, joint names, sequence counts, padding), and a reader checks those constant bytes and
unpacks only the doubles. bench/graph_speed.py prints both paths; back to back on a loaded 2-core
machine (2026-12-19): a message built as bytes in 1-4 us where rclpy's object and
serialize_message took 10-50 us, read in 0.5-5 us where deserialize_message took 9-92 us; per
tick, multi-process, building and (de)serialising went from 450-1000 us to 50-100 us of CPU, the
recorder from 1.8-2.7 ms to 1.4-1.8 ms (real-time factor, too noisy there to say more than not
worse: multi-process 0.05-0.09 against 0.04-0.06, composed 0.62-1.77 against 0.48-0.57).

Exact. The bytes are those a DDS subscriber receives for the message `topics.Messages` builds from
the same values (`cdr` explains that layout; test_tick_cdr checks them against real DDS delivery
and against `cdr.serialize`), so a bag, the live view and every subscriber outside the graph see
what they saw before, and rclpy's Publisher.publish sends bytes as they are.

Never a misread. A message from elsewhere (a user's node) may be any valid CDR of the topic's type:
other joint names, other sequence lengths, another frame_id, big endian, trailing padding. A reader
takes its fast path only when the message has the expected size and every constant byte of the
expected layout (so its structure, and the place of every value, is the expected one); any other
message is decoded by rclpy's deserialize_message and read by the same `topics` reader as before.
"""

import struct
from collections import namedtuple

from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from suspension_plant.corners import CORNERS

from . import topics as T
from .cdr import ENCAPSULATION

_U32 = struct.Struct("<I")
_BILLION = 1_000_000_000


class Layout:
    """The CDR of one message shape: constant bytes (structure) and variable primitives (values),
    in field order, as one little-endian struct. Built field by field (`stamp`, `string`, `count`,
    `doubles`); `pack(*values)` gives the bytes of the values, `unpack(data)` the values of bytes
    of this shape (None for any other)."""

    def __init__(self):
        self._pending = bytearray(ENCAPSULATION)
        self._size = 0  # bytes so far
        self._format = ["<"]
        self._parts = []  # (constant bytes or None, number of values after it)
        self._consts = []  # (index in the unpacked tuple, constant bytes)
        self._fields = 0  # struct fields so far
        self.values = 0  # variable values so far
        self.struct = None

    def _align(self, size):
        # alignment counts from the end of the encapsulation; padding is zero
        self._pending += bytes(-(self._size + len(self._pending) - len(ENCAPSULATION)) % size)

    def _variable(self, code, n):
        self._align(struct.calcsize(code))
        const = bytes(self._pending)
        if const:
            self._format.append(f"{len(const)}s")
            self._consts.append((self._fields, const))
            self._fields += 1
        self._size += len(const) + n * struct.calcsize(code)
        self._pending = bytearray()
        self._format.append(f"{n}{code}")
        self._parts.append((const or None, n))
        self._fields += n
        self.values += n
        return self

    def stamp(self):
        """A builtin_interfaces/Time: sec (int32), nanosec (uint32), two values."""
        self._variable("i", 1)
        return self._variable("I", 1)

    def doubles(self, n):
        """n float64 values (a fixed array, or the elements of a sequence after its `count`)."""
        return self._variable("d", n) if n else self

    def zeros(self, n):
        """n float64 fields that are constant 0.0 (a builder that never sets them)."""
        self._align(8)
        self._pending += bytes(8 * n)
        return self

    def string(self, text):
        data = text.encode()
        self._align(4)
        self._pending += _U32.pack(len(data) + 1) + data + b"\0"
        return self

    def count(self, n):
        """The element count of a sequence (an empty one adds no alignment after it)."""
        self._align(4)
        self._pending += _U32.pack(n)
        return self

    def done(self):
        const = bytes(self._pending)
        if const:
            self._format.append(f"{len(const)}s")
            self._consts.append((self._fields, const))
            self._parts.append((const, 0))
            self._fields += 1
        self.struct = struct.Struct("".join(self._format))
        # where each value is in the unpacked tuple, in value order
        self._where = [i for i in range(self._fields) if all(i != j for j, _ in self._consts)]
        return self

    def pack(self, *values):
        args, i = [], 0
        for const, n in self._parts:
            if const is not None:
                args.append(const)
            args.extend(values[i:i + n])
            i += n
        return self.struct.pack(*args)

    def unpack(self, data):
        """The values of `data` (a tuple whose value i is at `index(i)`), or None if `data` is not
        of this shape (another size, or a constant byte that differs)."""
        if len(data) != self.struct.size:
            return None
        fields = self.struct.unpack(data)
        for i, const in self._consts:
            if fields[i] != const:
                return None
        return fields

    def index(self, value):
        """The index in `unpack`'s tuple of value number `value`."""
        return self._where[value]


def joint_state_layout(names, lengths):
    """sensor_msgs/JointState, frame_id "", joints `names`, (position, velocity, effort) of
    `lengths` entries."""
    layout = Layout().stamp().string("").count(len(names))
    for name in names:
        layout.string(name)
    for n in lengths:
        layout.count(n).doubles(n)
    return layout.done()


def odometry_layout(built=False):
    """nav_msgs/Odometry, frame_id odom, child_frame_id base_link: values stamp (2), pose
    position (3) and orientation (4), its covariance (36), twist linear and angular (6), its
    covariance (36). `built`: only the fields `topics.Messages.odometry` sets are values (stamp,
    position.z, orientation, twist linear.z, angular.x, angular.y), the others constant zeros."""
    layout = Layout().stamp().string(T.ODOM_FRAME).string(T.BASE_FRAME)
    if built:
        return layout.zeros(2).doubles(5).zeros(36 + 2).doubles(3).zeros(1 + 36).done()
    return layout.doubles(7).doubles(36).doubles(6).doubles(36).done()


def accel_layout(built=False):
    """geometry_msgs/AccelStamped, frame_id base_link: values stamp (2), linear (3), angular (3)
    (`built`: stamp, linear.z, angular.x, angular.y, the fields `topics.Messages.accel` sets)."""
    layout = Layout().stamp().string(T.BASE_FRAME)
    return (layout.zeros(2).doubles(3).zeros(1) if built else layout.doubles(6)).done()


def clock_layout():
    """rosgraph_msgs/Clock: values its time (2)."""
    return Layout().stamp().done()


#: what a JointState reader of `topics` (road_values, strut_values, ...) reads of a message
JointValues = namedtuple("JointValues", "position velocity effort")
#: the JointState kinds: joint names, (position, velocity, effort) lengths, the `topics` reader of
#: their values (None: no node of the graph reads it, only the recorder, which keeps the bytes)
JOINT_KINDS = {"road": (CORNERS, (4, 0, 0), T.road_values),
               "strut_state": (T.STRUT_JOINTS, (3, 3, 3), T.strut_values),
               "plant_corners": (CORNERS, (4, 4, 4), None),
               "requested_force": (("strut",), (0, 1, 1), T.requested_values),
               "valve_command": (("valve",), (0, 1, 0), T.valve_flow)}


class TickCdr:
    """Builders (the bytes of the message `topics.Messages` builds from the same arguments) and
    readers ((tick, values) of a message's bytes, the values as the `topics` reader of that message
    gives them) of the per-tick messages, for control period dt_ns [ns]."""

    def __init__(self, dt_ns):
        self.dt_ns = dt_ns
        self.layouts = {kind: joint_state_layout(names, lengths) for kind, (names, lengths, _) in JOINT_KINDS.items()}
        self.layouts.update(odometry=odometry_layout(), accel=accel_layout(), clock=clock_layout())
        self._odom, self._accel = odometry_layout(built=True), accel_layout(built=True)
        self._strut, self._corners = self.layouts["strut_state"], self.layouts["plant_corners"]

    def _stamp(self, k):
        return divmod(k * self.dt_ns, _BILLION)

    # --- builders (the arguments of the `topics.Messages` method of the same name)
    def odometry(self, y, k):
        z, q, vz, wx, wy = T.odometry_fields(y)
        return self._odom.pack(*self._stamp(k), z, *q, vz, wx, wy)

    def accel(self, y, k):
        return self._accel.pack(*self._stamp(k), *T.accel_fields(y))

    def strut_state(self, y, i, k):
        position, velocity, effort = T.strut_fields(y, i)
        return self._strut.pack(*self._stamp(k), *position, *velocity, *effort)

    def plant_corners(self, y, k):
        position, velocity, effort = T.corner_fields(y)
        return self._corners.pack(*self._stamp(k), *position, *velocity, *effort)

    def clock(self, k):
        return self.layouts["clock"].pack(*self._stamp(k))

    def road(self, heights, k):
        return self.layouts["road"].pack(*self._stamp(k), *map(float, heights))

    def requested_force(self, force, rate, k):
        return self.layouts["requested_force"].pack(*self._stamp(k), float(rate), float(force))  # velocity, effort

    def valve_command(self, flow, k):
        return self.layouts["valve_command"].pack(*self._stamp(k), float(flow))

    # --- readers
    def reader(self, kind):
        """read(data) -> (tick, values) of the messages of `kind`: "road" (values as
        `topics.road_values` gives them), "strut_state" (`strut_values`), "requested_force"
        (`requested_values`), "valve_command" (`valve_flow`), "odometry" (`odom_values`), "accel"
        (`accel_core`); "clock" -> its tick."""
        layout, dt_ns, tick_of = self.layouts[kind], self.dt_ns, T.tick_of
        cls, slow, fast = self._reading(kind, layout)
        s = layout.index(0)  # the stamp's sec, nanosec

        def read(data):
            f = layout.unpack(data)
            if f is None:
                return slow(deserialize_message(data, cls))
            return tick_of(f[s], f[s + 1], dt_ns), fast(f)

        if kind == "clock":
            return lambda data: read(data)[0]
        return read

    def _reading(self, kind, layout):
        """(message class, (tick, values) of a message object, values of `layout.unpack`'s fields)."""
        dt_ns, stamp_tick = self.dt_ns, T.stamp_tick
        if kind in JOINT_KINDS:
            read_values = JOINT_KINDS[kind][2]
            slices, value = [], 2  # after the stamp's two values
            for n in JOINT_KINDS[kind][1]:
                start = layout.index(value) if n else 0
                slices.append(slice(start, start + n))
                value += n
            p, v, e = slices
            return JointState, lambda msg: (stamp_tick(msg.header.stamp, dt_ns), read_values(msg)), \
                lambda f: read_values(JointValues(f[p], f[v], f[e]))
        if kind == "odometry":
            pose, twist = layout.index(2) + 2, layout.index(45) + 2  # position.z; twist linear.z
            core = T.odom_core
            return Odometry, lambda msg: (stamp_tick(msg.header.stamp, dt_ns), T.odom_values(msg)), \
                lambda f: core(f[pose], f[pose + 1:pose + 5], f[twist], f[twist + 1], f[twist + 2])
        if kind == "accel":
            a, of = layout.index(2) + 2, T.accel_of  # linear.z
            return AccelStamped, lambda msg: (stamp_tick(msg.header.stamp, dt_ns), T.accel_core(msg)), \
                lambda f: of(f[a], f[a + 1], f[a + 2])
        return Clock, lambda msg: (stamp_tick(msg.clock, dt_ns), None), lambda f: None
