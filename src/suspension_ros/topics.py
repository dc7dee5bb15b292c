"""The ROS 2 topic contract of the graph, in one place: names, types, QoS, who publishes and who
subscribes, and every conversion between the core's arrays and messages.

Units are SI throughout. Every per-tick message is stamped with the SIM time of its tick,
t_k = k * period (`tick_stamp`), so a message says which control tick it belongs to.

Signs. The core uses z up, roll theta positive left side up, pitch phi positive FRONT UP (the
paper's sign, `suspension_plant.model`). REP 103 (x forward, y left, z up) has positive rotation
about +x = left side up (same as the core) and positive rotation about +y = NOSE DOWN. So every
pitch, pitch rate and pitch acceleration is NEGATED in messages; roll and heave are not. The
conversions below are the only place that flips it.

Body acceleration. `/body/accel` (geometry_msgs/AccelStamped) carries the body's kinematic
accelerations as the core computes them: linear.z = z_s'' with gravity balanced (0 at rest, NOT
the +g a strapdown IMU reads), angular.x = theta'', angular.y = -phi''. sensor_msgs/Imu was not
used because it has no field for angular accelerations, which the body law needs, and its
linear_acceleration convention includes gravity.

JointState as a stamped named vector. Strut, valve, road and per-corner plant signals use
sensor_msgs/JointState (stamped, named, float64): the meaning of every entry is in TOPICS and in
the converters' docstrings; unused entries are NaN.
"""

import json
import math
from dataclasses import dataclass

import numpy as np

from suspension_controller.attitude import quaternion_from_roll_pitch, roll_pitch_from_quaternion
from suspension_plant import model as m
from suspension_plant.corners import CORNERS, N_CORNERS

# ---------------------------------------------------------------- names

CLOCK = "/clock"
ROAD = "/road"
DIAGNOSTICS = "/diagnostics"
RECORDER_ACK = "/metrics/ack"
COMFORT = "/metrics/comfort"
CONTROLLER_SWAP = "/controller_swap"
LOST_NODES = "/lost_nodes"
PASSIVE_NS = "/passive"
# relative names: resolved in the node's namespace ("/" for the plant, "/passive" for the reference,
# "/<corner>" for a strut node)
BODY_ODOM = "body/odom"
BODY_ACCEL = "body/accel"
#: the passive reference's body acceleration, which the recorder steps and publishes
PASSIVE_ACCEL = f"{PASSIVE_NS}/{BODY_ACCEL}"
PLANT_CORNERS = "plant/corners"
STRUT_STATE = "strut_state"
REQUESTED_FORCE = "requested_force"
VALVE_COMMAND = "valve_command"

ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
STRUT_JOINTS = ("piston", "cylinder", "accumulator")


def corner_topic(corner, name):
    """Absolute name of a per-corner topic, e.g. ("fr", "valve_command") -> /fr/valve_command."""
    return f"/{corner}/{name}"


def absolute(namespace, name):
    """Absolute name of relative topic `name` in `namespace` ("/" or "/passive")."""
    return f"{namespace.rstrip('/')}/{name}"


# ---------------------------------------------------------------- QoS

def _qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile, ReliabilityPolicy, HistoryPolicy, DurabilityPolicy


#: depth of every per-tick topic: lockstep keeps the backlog below `recorder_lag` ticks (20 by
#: default), real time at 1 kHz buffers half a second of a stalled subscriber
TICK_DEPTH = 500


def tick_qos():
    """Per-tick data: reliable, volatile, keep last TICK_DEPTH (KEEP_ALL throttles rclpy)."""
    QoSProfile, Rel, Hist, Dur = _qos()
    return QoSProfile(history=Hist.KEEP_LAST, depth=TICK_DEPTH, reliability=Rel.RELIABLE,
                      durability=Dur.VOLATILE)


def clock_qos():
    """/clock publisher: reliable so the recorder can keep every sample; a rosgraph-convention
    subscriber (best effort, depth 1, as rclpy's TimeSource) matches it too."""
    return tick_qos()


def status_qos():
    """/diagnostics, /metrics/comfort, /metrics/ack: reliable, volatile, depth 100."""
    QoSProfile, Rel, Hist, Dur = _qos()
    return QoSProfile(history=Hist.KEEP_LAST, depth=100, reliability=Rel.RELIABLE, durability=Dur.VOLATILE)


def lost_qos():
    """/lost_nodes: reliable, transient local, keep last 1 (each message holds every event so far,
    so a node that joins late learns them all)."""
    QoSProfile, Rel, Hist, Dur = _qos()
    return QoSProfile(history=Hist.KEEP_LAST, depth=1, reliability=Rel.RELIABLE, durability=Dur.TRANSIENT_LOCAL)


def recorded_qos(offered):
    """A replayed topic's QoS: the recorded publishers' reliability and durability (`offered`, the
    bag's offered_qos_profiles), depth TICK_DEPTH (KEEP_ALL throttles rclpy)."""
    QoSProfile, Rel, Hist, Dur = _qos()
    first = offered[0] if offered else {}
    return QoSProfile(history=Hist.KEEP_LAST, depth=TICK_DEPTH,
                      reliability=Rel.BEST_EFFORT if first.get("reliability") == "best_effort" else Rel.RELIABLE,
                      durability=Dur.TRANSIENT_LOCAL if first.get("durability") == "transient_local" else Dur.VOLATILE)


# ---------------------------------------------------------------- the table

@dataclass(frozen=True)
class Topic:
    """One topic: absolute name, type (pkg/msg/Type), publisher node, subscriber nodes (node
    keys of `graph_nodes`), rate, units, per_tick (one message per control tick)."""

    name: str
    type: str
    publisher: str
    subscribers: tuple
    rate: str
    units: str
    per_tick: bool = True

    @property
    def qos(self):
        return "reliable, volatile, keep last 500" if self.per_tick else "reliable, volatile, keep last 100"


def node_keys(controller_has_body=True, standby=()):
    """Fully qualified names of the nodes of a graph (the `graph` parameter every node gets).
    `standby`: (set name, has body law) of each hot-standby controller set, whose nodes live under
    /<set> (/<set>/body_controller, /<set>/<c>/strut_controller); the set under test is in /."""
    nodes = ["/road_generator", "/plant"]
    for prefix, body in [("", controller_has_body)] + [(f"/{name}", b) for name, b in standby]:
        nodes += set_node_names(prefix, body)
    nodes.append("/metrics")
    return nodes


def set_node_names(prefix, has_body):
    """Fully qualified names of the nodes of the controller set under namespace prefix `prefix`
    ("" for the set under test, "/<set>" for another): <prefix>/body_controller if the set
    `has_body` (a body level), then <prefix>/<c>/strut_controller for each corner. The one naming
    rule of a set's nodes; `set_of` reads it back."""
    return ([f"{prefix}/body_controller"] if has_body else []) + [f"{prefix}/{c}/strut_controller" for c in CORNERS]


def set_of(fqn):
    """(prefix, corner) of a controller node named by `set_node_names` (corner None for a body
    controller), e.g. "/adaptive/fr/strut_controller" -> ("/adaptive", "fr"); None if `fqn` is not
    one (a set's prefix is "" or one name segment)."""
    head, _, name = fqn.rpartition("/")
    corner = None
    if name == "strut_controller":
        head, _, corner = head.rpartition("/")
        if corner not in CORNERS:
            return None
    elif name != "body_controller":
        return None
    if not fqn.startswith("/") or (head and (head.count("/") != 1 or not head.startswith("/") or head == "/")):
        return None
    return head, corner


def controller_sets(graph):
    """[(prefix, has body law)] of the controller sets of a graph, the root set ("") first: a set
    is the strut controllers under one namespace prefix ("" or "/<set>")."""
    named = [set_of(g) for g in graph]
    prefixes = list(dict.fromkeys(found[0] for found in named if found and found[1] is not None))
    return [(p, (p, None) in named) for p in prefixes]


def topics(graph=None):
    """The topic table of a graph (list of Topic), given the node names it runs (default: the full
    graph of a controller with a body law)."""
    graph = list(graph or node_keys())
    sets = controller_sets(graph)
    bodies = [f"{p}/body_controller" for p, body in sets if body]
    rec = ["/metrics"] if "/metrics" in graph else []
    table = [
        Topic(CLOCK, "rosgraph_msgs/msg/Clock", "/plant", tuple(["/road_generator"] + rec), "1 per tick",
              "s (sim time)"),
        Topic(ROAD, "sensor_msgs/msg/JointState", "/road_generator", tuple(["/plant"] + rec), "1 per tick",
              "name [fr, fl, rl, rr], position z_r [m] up, at the stamp's tick"),
        Topic("/body/odom", "nav_msgs/msg/Odometry", "/plant", tuple(bodies + rec),
              "1 per tick", "pose.position.z z_s [m]; orientation q(roll theta, pitch -phi) ; "
              "twist.linear.z z_s' [m/s], twist.angular.x theta' , .y -phi' [rad/s] (Euler-angle rates)"),
        Topic("/body/accel", "geometry_msgs/msg/AccelStamped", "/plant", tuple(bodies + rec), "1 per tick",
              "linear.z z_s'' [m/s^2] (gravity balanced), angular.x theta'', .y -phi'' [rad/s^2]"),
    ]
    for c in CORNERS:
        table.append(Topic(corner_topic(c, STRUT_STATE), "sensor_msgs/msg/JointState", "/plant",
                           tuple([f"{p}/{c}/strut_controller" for p, _ in sets] + rec), "1 per tick",
                           "name [piston, cylinder, accumulator]; position [s_c m, p_c Pa, p_a Pa]; "
                           "velocity [s_c' m/s, nan, nan]; effort [F_s N (load cell), nan, nan]"))
    table.append(Topic(absolute("/", PLANT_CORNERS), "sensor_msgs/msg/JointState", "/plant", tuple(rec),
                       "1 per tick", "name [fr, fl, rl, rr]; position z_us [m]; velocity applied valve "
                       "flow u [m^3/s] (after dead zone, saturation); effort tyre force F_t [N]"))
    for prefix, body in sets:
        if body:
            for c in CORNERS:
                table.append(Topic(f"{prefix}{corner_topic(c, REQUESTED_FORCE)}", "sensor_msgs/msg/JointState",
                                   f"{prefix}/body_controller", tuple([f"{prefix}/{c}/strut_controller"] + rec),
                                   "1 per tick", "name [strut]; effort [F_r N]; velocity [F_r' N/s]"))
    for prefix, _ in sets:
        for c in CORNERS:
            table.append(Topic(f"{prefix}{corner_topic(c, VALVE_COMMAND)}", "sensor_msgs/msg/JointState",
                               f"{prefix}/{c}/strut_controller", tuple(["/plant"] + rec), "1 per tick",
                               "name [valve]; velocity [u commanded m^3/s]"
                               + ("; hot standby: applied only while its set is selected" if prefix else "")))
    if rec:  # the recorder steps the passive reference from /road (`plant_run.PassiveReference`)
        table.append(Topic(PASSIVE_ACCEL, "geometry_msgs/msg/AccelStamped", "/metrics", (),
                           "1 per tick", "as /body/accel, passive reference (u = 0), stepped by the recorder; "
                           "none after its fault"))
    table.append(Topic(DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray", "every node", tuple(rec),
                       "1 Hz + start + final + each fault change", "KeyValue strings (JSON)", per_tick=False))
    # every graph: a set may join while it runs (`runtime_sets`)
    table.append(Topic(CONTROLLER_SWAP, "diagnostic_msgs/msg/DiagnosticArray", "/plant", tuple(rec),
                       "1 per swap", "stamp = swap tick t_k (first tick of the new set); status name "
                       "/plant, values from, to, tick, gap_s", per_tick=False))
    if rec:
        table.append(Topic(RECORDER_ACK, "std_msgs/msg/Header", "/metrics", ("/plant",),
                           "every ack_every (5) ticks + 50 Hz when changed", "stamp = last tick recorded on every "
                           "plant and road topic", per_tick=False))
        table.append(Topic(COMFORT, "diagnostic_msgs/msg/DiagnosticArray", "/metrics", (),
                           "2 Hz", "live Jc, Ja [-] and RMS values", per_tick=False))
    return table


def set_topic(name, corner, kind):
    """The topic of `kind` (VALVE_COMMAND or REQUESTED_FORCE) of `corner` of controller set `name`
    joined at run time (/<name>/<c>/<kind>)."""
    return f"/{name}/{corner}/{kind}"


def runtime_sets(topic_names, graph, known=()):
    """{set name: has a body level} of the controller sets the topics show that joined while the
    graph runs: neither a set of the launched `graph` (node names) nor one of the `known` names. A
    set NAME is there once /NAME/<c>/valve_command exists for all four corners (a body level once
    /NAME/<c>/requested_force does too)."""
    known = set(known) | {prefix.strip("/") for prefix, _ in controller_sets(graph)}
    found = {}
    for topic in topic_names:
        parts = topic.split("/")
        if len(parts) == 4 and parts[3] == VALVE_COMMAND and parts[2] == CORNERS[0] and parts[1] not in known:
            name = parts[1]
            if name and name != PASSIVE_NS.strip("/") and all(set_topic(name, c, VALVE_COMMAND) in topic_names
                                                              for c in CORNERS):
                found[name] = all(set_topic(name, c, REQUESTED_FORCE) in topic_names for c in CORNERS)
    return found


def runtime_set_topics(topic_names, names):
    """The command topics (valve commands, requested forces) of the sets `names` that joined while
    the graph runs (`runtime_sets`) among `topic_names`, sorted: a set's body level may come up
    after its struts, so a caller asks again."""
    mine = (set_topic(name, c, kind) for name in names for c in CORNERS for kind in (VALVE_COMMAND, REQUESTED_FORCE))
    return sorted(t for t in mine if t in topic_names)


def subscribers_of(topic_name, graph):
    """The nodes (fully qualified names) whose subscriptions a publisher of `topic_name` waits for
    before its first message."""
    for t in topics(graph):
        if t.name == topic_name:
            return t.subscribers
    raise KeyError(f"{topic_name} is not a topic of this graph")


def table_markdown(graph=None):
    """The docs table of the topics (docs/graph.md)."""
    rows = ["| topic | type | rate | publisher | subscribers | units / layout | QoS |", "|---|---|---|---|---|---|---|"]
    for t in topics(graph):
        rows.append(f"| `{t.name}` | {t.type} | {t.rate} | {t.publisher} | {', '.join(t.subscribers) or '-'} "
                    f"| {t.units} | {t.qos} |")
    return "\n".join(rows)


# ---------------------------------------------------------------- time

def period_ns(rate_hz):
    """Control period [ns]; refuses a rate whose period is not a whole number of nanoseconds
    (stamps would not name ticks exactly)."""
    ns = 1e9 / float(rate_hz)
    if abs(ns - round(ns)) > 1e-6:
        raise ValueError(f"control_rate_hz {rate_hz} gives a period of {ns} ns, not whole nanoseconds")
    return int(round(ns))


def set_stamp(msg_stamp, ns):
    """Write the time `ns` [ns, integer] into a builtin_interfaces/Time."""
    msg_stamp.sec, msg_stamp.nanosec = divmod(ns, 1_000_000_000)


def tick_stamp(msg_stamp, k, dt_ns):
    """Write the stamp of tick k (t_k = k dt) into a builtin_interfaces/Time."""
    set_stamp(msg_stamp, k * dt_ns)


def stamp_tick(stamp, dt_ns):
    """The tick index of a stamp."""
    return tick_of(stamp.sec, stamp.nanosec, dt_ns)


def tick_of(sec, nanosec, dt_ns):
    """The tick index of the time sec + nanosec."""
    return int(round((sec * 1_000_000_000 + nanosec) / dt_ns))


def stamp_seconds(stamp):
    """A builtin_interfaces/Time in seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def raw_stamp_ns(data):
    """Stamp [ns] of a raw little-endian CDR message that starts with a std_msgs/Header or is a
    rosgraph_msgs/Clock (both begin with builtin_interfaces/Time), without deserialising."""
    sec = int.from_bytes(data[4:8], "little", signed=True)
    return sec * 1_000_000_000 + int.from_bytes(data[8:12], "little")


# ---------------------------------------------------------------- messages <-> core arrays

_NAN2 = (math.nan, math.nan)


def odometry_fields(y):
    """(pose position.z, orientation (x, y, z, w), twist linear.z, angular.x, angular.y) of the
    /body/odom of outputs y: heave, roll, pitch (REP 103: -phi) and their rates."""
    q = quaternion_from_roll_pitch(float(y[m.Y_ROLL]), -float(y[m.Y_PITCH]))
    return float(y[m.Y_HEAVE]), q, float(y[m.Y_HEAVE_RATE]), float(y[m.Y_ROLL_RATE]), -float(y[m.Y_PITCH_RATE])


def accel_fields(y):
    """(linear.z, angular.x, angular.y) of the /body/accel of outputs y: z_s'', theta'', -phi''."""
    return float(y[m.Y_HEAVE_ACC]), float(y[m.Y_ROLL_ACC]), -float(y[m.Y_PITCH_ACC])


def strut_fields(y, i):
    """(position, velocity, effort) lists of corner i's strut_state of outputs y."""
    return ([float(y[m.Y_STROKE + i]), float(y[m.Y_CYL_P + i]), float(y[m.Y_ACC_P + i])],
            [float(y[m.Y_STROKE_RATE + i]), *_NAN2], [float(y[m.Y_STRUT_FORCE + i]), *_NAN2])


def corner_fields(y):
    """(position, velocity, effort) lists of the /plant/corners of outputs y."""
    return (y[m.Y_WHEEL_Z:m.Y_WHEEL_Z + 4].tolist(), y[m.Y_VALVE_FLOW:m.Y_VALVE_FLOW + 4].tolist(),
            y[m.Y_TYRE_FORCE:m.Y_TYRE_FORCE + 4].tolist())


class Messages:
    """Message builders and readers. All take or give the core's arrays and signs. A builder makes
    a new message every time: a published message is never mutated afterwards (in the composed
    process its subscribers get that very object, `intraprocess`)."""

    def __init__(self, dt_ns):
        from geometry_msgs.msg import AccelStamped
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        self.dt_ns = dt_ns
        self.JointState, self.Odometry, self.AccelStamped, self.Clock = JointState, Odometry, AccelStamped, Clock

    # --- plant outputs y (N_OUT,) at tick k
    def odometry(self, y, k):
        """nav_msgs/Odometry: heave, roll, pitch (REP 103: -phi) and their rates."""
        msg = self.Odometry()
        tick_stamp(msg.header.stamp, k, self.dt_ns)
        msg.header.frame_id, msg.child_frame_id = ODOM_FRAME, BASE_FRAME
        pose, tw = msg.pose.pose, msg.twist.twist
        pose.position.z, q, tw.linear.z, tw.angular.x, tw.angular.y = odometry_fields(y)
        pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = q
        return msg

    def accel(self, y, k):
        """geometry_msgs/AccelStamped: z_s'' (gravity balanced), theta'', -phi''."""
        msg = self.AccelStamped()
        tick_stamp(msg.header.stamp, k, self.dt_ns)
        msg.header.frame_id = BASE_FRAME
        msg.accel.linear.z, msg.accel.angular.x, msg.accel.angular.y = accel_fields(y)
        return msg

    def strut_state(self, y, i, k):
        """Corner i: position [s_c m, p_c Pa, p_a Pa], velocity [s_c' m/s, nan, nan],
        effort [F_s N, nan, nan]."""
        msg = self.JointState(name=list(STRUT_JOINTS))
        tick_stamp(msg.header.stamp, k, self.dt_ns)
        msg.position, msg.velocity, msg.effort = strut_fields(y, i)
        return msg

    def plant_corners(self, y, k):
        """name [fr, fl, rl, rr]; position z_us [m], velocity applied flow u [m^3/s], effort F_t [N]."""
        msg = self.JointState(name=list(CORNERS))
        tick_stamp(msg.header.stamp, k, self.dt_ns)
        msg.position, msg.velocity, msg.effort = corner_fields(y)
        return msg

    def clock(self, k):
        msg = self.Clock()
        tick_stamp(msg.clock, k, self.dt_ns)
        return msg

    def road(self, heights, k):
        """name [fr, fl, rl, rr], position z_r [m] of sample k."""
        msg = self.JointState(name=list(CORNERS))
        tick_stamp(msg.header.stamp, k, self.dt_ns)
        msg.position = [float(h) for h in heights]
        return msg

    def requested_force(self, force, rate, k):
        """name [strut]; effort [F_r N]; velocity [F_r' N/s]."""
        msg = self.JointState(name=["strut"])
        tick_stamp(msg.header.stamp, k, self.dt_ns)
        msg.effort = [float(force)]
        msg.velocity = [float(rate)]
        return msg

    def valve_command(self, flow, k):
        """name [valve]; velocity [commanded flow u m^3/s]."""
        msg = self.JointState(name=["valve"])
        tick_stamp(msg.header.stamp, k, self.dt_ns)
        msg.velocity = [float(flow)]
        return msg

    def swap(self, name, event):
        """/controller_swap: the swap `event` {from, to, tick, ...} of node `name` (the plant), stamped
        with the first tick of the new set."""
        msg = diagnostic_array(name, f"{event['from']} -> {event['to']}", event)
        tick_stamp(msg.header.stamp, event["tick"], self.dt_ns)
        return msg


def odom_values(odom):
    """(heave, roll, pitch, their rates) (6,) in core signs of an Odometry."""
    o, tw = odom.pose.pose.orientation, odom.twist.twist
    return odom_core(odom.pose.pose.position.z, (o.x, o.y, o.z, o.w), tw.linear.z, tw.angular.x, tw.angular.y)


def odom_core(z, q, vz, wx, wy):
    """`odom_values` of an Odometry's position.z, orientation q (x, y, z, w), twist linear.z,
    angular.x, angular.y."""
    roll, pitch_rep = roll_pitch_from_quaternion(*q)
    return np.array((z, roll, -pitch_rep, vz, wx, -wy))


def accel_values(accel):
    """(z_s'', theta'', phi'') (3,) in core signs of an AccelStamped."""
    return np.array(accel_core(accel))


def body_measurement(pose_rates, accelerations):
    """BodyMeasurement (B = 1, core signs) of `odom_values` and `accel_values` arrays."""
    from suspension_controller.signals import BodyMeasurement
    return BodyMeasurement(*(np.array([v], dtype=float) for v in (*pose_rates, *accelerations)))


def strut_values(msg):
    """(s_c, s_c', p_c, p_a, F_s) (5,) of a strut_state JointState."""
    p, v, e = msg.position, msg.velocity, msg.effort
    return np.array((p[0], v[0], p[1], p[2], e[0]))


def strut_measurement(values, corner_index):
    """StrutMeasurement (B = 1, C = 1) of a `strut_values` array."""
    from suspension_controller.signals import StrutMeasurement
    return StrutMeasurement(*(np.array([[v]], dtype=float) for v in values), (corner_index,))


def road_values(msg):
    """Road heights z_r (4,) [m] (fr, fl, rl, rr) of a /road JointState."""
    return np.array(msg.position, dtype=float)


def requested_values(msg):
    """(F_r [N], F_r' [N/s]) (2,) of a requested_force JointState."""
    return np.array((msg.effort[0], msg.velocity[0]))


def valve_flow(msg):
    """Commanded flow u [m^3/s] of a valve_command JointState."""
    return float(msg.velocity[0])


def accel_core(msg):
    """(z_s'', theta'', phi'') in core signs of an AccelStamped."""
    a = msg.accel
    return accel_of(a.linear.z, a.angular.x, a.angular.y)


def accel_of(linear_z, angular_x, angular_y):
    """`accel_core` of an AccelStamped's accel.linear.z, angular.x, angular.y."""
    return linear_z, angular_x, -angular_y


__all__ = ["CORNERS", "N_CORNERS", "Messages", "Topic", "topics", "node_keys", "table_markdown"]


def diagnostic_array(name, message, values, level=0, encode=json.dumps):
    """diagnostic_msgs/DiagnosticArray (unstamped) of one status of `name`: level (0 OK, 1 warning,
    2 error), message, and `values` {key: value} as KeyValue strings made by `encode` (JSON: what
    `diagnostic_status` reads back)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    status = DiagnosticStatus(level=bytes([level]), name=name, message=message, hardware_id="suspension_sil",
                              values=[KeyValue(key=k, value=encode(v)) for k, v in values.items()])
    return DiagnosticArray(status=[status])


#: why a node is lost (the `event` value of a /lost_nodes status): its process exited, it left
#: the ROS graph, or its lifecycle left the active state
LOST_EVENTS = ("exited", "left", "inactive")


def lost_nodes(events):
    """The /lost_nodes message of `events` [(node fqn, event, reason)], oldest first: one
    DiagnosticStatus (level STALE) per event, named by the node."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    return DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.STALE, name=node, message=reason,
                                                    hardware_id="suspension_sil",
                                                    values=[KeyValue(key="event", value=event)])
                                   for node, event, reason in events])


def lost_events(msg):
    """[(node fqn, event, reason)] of a /lost_nodes message, oldest first."""
    return [(st.name, next((kv.value for kv in st.values if kv.key == "event"), "exited"), st.message)
            for st in msg.status]


def diagnostic_status(status):
    """(level int, message, {key: value}) of a diagnostic_msgs/DiagnosticStatus; values are
    JSON where they parse (our nodes publish JSON), else the raw string."""
    values = {}
    for kv in status.values:
        try:
            values[kv.key] = json.loads(kv.value)
        except ValueError:
            values[kv.key] = kv.value
    level = status.level[0] if isinstance(status.level, bytes) else status.level
    return level, status.message, values
