"""ROS 2 node `metrics`: the recorder and the live comfort metrics.

Recording: every topic of the graph is subscribed with raw=True and written as received (CDR
bytes; the time the recorder took it as publish time; the log time is sim time in lockstep, as
`ros2 bag record --use-sim-time` writes it: a message's own stamp, or the latest /clock for
/diagnostics, whose statuses are not stamped; in real time the receive time) into `out` (run.mcap) with
`BagWriter`; metadata: the full parameter set, seed, command line, project version, the injected
faults and the ROS domain. The open chunk is flushed on a steady-clock timer (`flush_period`,
<= 0.5 s), and the bag is closed in `finally`, so SIGINT and SIGTERM leave a complete file.

It acknowledges the recorded ticks on /metrics/ack (lockstep flow control), publishes Jc and Ja
so far on /metrics/comfort at `live_rate_hz` (the final values are printed at the end), and
closes the bag and exits 0 once the final status and messages of every node not gone (the
launcher's /lost_nodes) are in, or, as a last resort, `finish_timeout` after the active plant
finished (`suspension_ros.recording` decides each).

Passive reference (`plant_run.PassiveReference`): the recorder steps the passive car (valves
closed, from the closed-loop equilibrium of `controller` on road sample 0, where the active car
starts) on each road sample as it records it, and writes and publishes its /passive/body/accel
(the bytes, stamp and log time the plant's own accel has) before that sample is acknowledged, so
lockstep's flow control covers it. Its PlantFault is the reference's end, not the run's: no more
/passive/body/accel, and the status says `reference_fault` {message, t} (level warning), which
the report reads. `reference`: settings of the configuration for the reference alone (what-if
physics, and the test of that fault).

Live view: with `live` = [HOST:]PORT every recorded message, and the live comfort indices, are
also served over the Foxglove WebSocket protocol (`suspension_ros.live_view`); a slow viewer loses
messages there, never in the bag.
"""

import json
import sys
import time
import warnings

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped
from rclpy.serialization import deserialize_message
from std_msgs.msg import Header

from suspension_bag import BagWriter, message_class
from suspension_config.loader import ConfigError, ConfigWarning, load_config
from suspension_params import FLOAT, INT, STR, Param
from suspension_ros import topics as T
from suspension_ros.cdr import serialize
from suspension_ros.live_view import LiveView
from suspension_ros.node_base import GraphNode, main_for
from suspension_ros.plant_run import PassiveReference
from suspension_ros.recording import Acknowledgements, LiveComfort, RunEnd, acknowledged_topics, run_metadata
from suspension_ros.tick_cdr import TickCdr

#: how often [s] the recorder looks for controller sets that joined the running graph
SET_SCAN_S = 0.5
JOINT_STATE = "sensor_msgs/msg/JointState"


class Metrics(GraphNode):
    SECTION = "metrics"
    USES_REST = True  # it steps the passive reference from the active car's rest state
    LOCAL = (
        Param("out", STR, "run.mcap", "", "path of the MCAP bag to write"),
        Param("controller", STR, "sliding", "", "controller under test (metadata), whose closed-loop "
              "equilibrium on road sample 0 the passive reference starts from"),
        Param("reference", STR, "", "", "';'-separated KEY=VALUE settings of the configuration (as --set takes "
              "them) for the passive reference alone, e.g. another bump stop ('': the run's configuration)"),
        Param("command_line", STR, "", "", "command line of the run (metadata)"),
        Param("mode", STR, "lockstep", "", "timing mode (metadata)", choices=("lockstep", "realtime")),
        Param("faults", STR, "", "", "the run's injected faults, ';'-separated specs (metadata: regress applies "
              "them again)"),
        Param("live_rate_hz", FLOAT, 2.0, "Hz", "rate of /metrics/comfort", min=0.1, max=50.0, read_only=False),
        Param("flush_period", FLOAT, 0.02, "s", "bag flush period on the steady clock", min=0.01, max=0.5),
        Param("ack_every", INT, 5, "", "ticks between two recorder acknowledgements", min=1, max=100),
        Param("live", STR, "", "", "serve what is recorded, live, over the Foxglove WebSocket protocol at "
              "[HOST:]PORT ('': no live view)"),
        Param("finish_timeout", FLOAT, 10.0, "s", "wall time to wait for missing final statuses of live nodes "
              "after the plant finished (a node gone is not waited for)", min=0.1, max=600.0, read_only=False),
    )

    def __init__(self, args=None, cli_args=None):
        super().__init__("metrics", args, cli_args)
        rate = self.config.shared["control_rate_hz"]
        self.dt, self.dt_ns = 1.0 / rate, T.period_ns(rate)
        n = int(round(self.param("duration") * rate))
        self.bag = BagWriter(self.param("out"), run_metadata(
            self.config, self.graph, self.context.get_domain_id(),
            *(self.param(p) for p in ("command_line", "controller", "mode", "duration", "faults"))))
        table = T.topics(self.graph)
        self.view = LiveView(self.param("live"), [(t.name, t.type) for t in table]) if self.param("live") else None
        self.acks = Acknowledgements(acknowledged_topics(table), self.param("ack_every"))
        self.cdr = TickCdr(self.dt_ns)
        self.read_accel, self.read_road = self.cdr.reader("accel"), self.cdr.reader("road")
        self.reference = PassiveReference(self._reference_config(), self.config, self.param("controller"),
                                          self.config.nodes["plant"]["substeps"], n)
        if self.param("reference"):
            self.bag.update_metadata({"reference": self.param("reference")})
        self.passive_pub = self.create_publisher(AccelStamped, T.PASSIVE_ACCEL, T.tick_qos())
        self.comfort = LiveComfort("/body/accel", T.PASSIVE_ACCEL, n, self.dt,
                                   self.config.nodes["metrics"]["warmup"])
        self.end = RunEnd([g for g in self.graph if g != "/metrics"])
        self.watch_lost(self.on_lost)
        self.closed = False
        self.sim_log = self.param("mode") == "lockstep"
        self.clock_ns = None  # the latest /clock: the log time of an unstamped message in lockstep
        self.lost = []  # {"node", "event", "reason", "t"} of each node the launcher said is lost, oldest first
        for t in table:
            self._record(t.name, t.type, t.per_tick, t.publisher != "/metrics")
        self.joined, self.joined_topics = set(), set()  # the controller sets that joined while the graph runs
        self.housekeeping_timer(SET_SCAN_S, self.discover_sets)
        self.ack_pub = self.create_publisher(Header, T.RECORDER_ACK, T.status_qos())
        self.comfort_pub = self.create_publisher(DiagnosticArray, T.COMFORT, T.status_qos())
        self.housekeeping_timer(self.param("flush_period"), self.bag.flush)
        self.create_timer(0.02, self.on_timer, clock=self.steady)
        self._live_timer = self.housekeeping_timer(1.0 / self.param("live_rate_hz"), self.publish_live)

    def _reference_config(self):
        """The configuration of the passive reference: the run's, with `reference`'s settings."""
        sets = [s.strip() for s in self.param("reference").split(";") if s.strip()]
        if not sets:
            return self.config
        preset, files, run_sets = self.config_layers
        try:
            with warnings.catch_warnings():  # the run's own warnings were said by the launcher
                warnings.simplefilter("ignore", ConfigWarning)
                return load_config(preset, files, list(run_sets) + sets, rest_check=False)
        except ConfigError as exc:
            raise SystemExit(f"{self.get_fully_qualified_name()}: parameter reference: {exc}") from None

    def _record(self, name, type_name, per_tick, subscribe=True):
        qos = T.tick_qos() if per_tick else T.status_qos()
        self.bag.add_topic(name, type_name, qos)
        if subscribe:
            self.create_subscription(message_class(type_name, name), name, self._recorder(name), qos, raw=True)

    def discover_sets(self):
        """Record the topics of controller sets that joined the running graph (as the plant finds them)."""
        if self.closed:
            return
        topics = {name for name, _ in self.get_topic_names_and_types()}
        self.joined |= set(T.runtime_sets(topics, self.graph, self.joined))
        # a set's body level may come up after its struts: every scan looks for its topics
        for topic in T.runtime_set_topics(topics - self.joined_topics, self.joined):
            self.joined_topics.add(topic)
            self._record(topic, JOINT_STATE, True)
            if self.view:
                self.view.add_topic(topic, JOINT_STATE)

    def on_lost(self, node, event, reason):
        # every loss goes into the report, a body controller's too (the plant hears only of the
        # nodes whose commands it applies); t: the sim time the recorder had reached, if any
        self.lost.append({"node": node, "event": event, "reason": reason,
                          "t": None if self.clock_ns is None else self.clock_ns * 1e-9})
        if event != "inactive":  # an inactive node still ends with the run and sends its final status
            self.end.gone(node)

    # ---------------------------------------------------------------- recording
    def _recorder(self, topic):
        write, acked, accel, diag, road = self.bag.write, topic in self.acks.last, topic in self.comfort.acc, \
            topic == T.DIAGNOSTICS, topic == T.ROAD
        offer = self.view.offer if self.view else None
        now, clock, sim_log, raw_stamp_ns, dt_ns = time.time_ns, topic == T.CLOCK, self.sim_log, T.raw_stamp_ns, \
            self.dt_ns
        read_accel = self.read_accel

        def callback(data):
            # rclpy's EventsExecutor cannot pass MessageInfo to raw callbacks: the send time is not
            # known, publish time = the time the recorder took the message
            if self.closed:
                return
            wall, stamp = now(), raw_stamp_ns(data)
            if clock:
                self.clock_ns = max(0, stamp)
            if sim_log:
                t = (self.clock_ns or 0) if diag else max(0, stamp)
            else:
                t = wall
            write(topic, data, t, wall)
            if offer:
                offer(topic, data, t)
            if acked:
                k = (stamp + dt_ns // 2) // dt_ns
                if road:  # the reference's tick is in the bag before the road sample is acknowledged
                    self.step_reference(data)
                if self.acks.recorded(topic, k):
                    self.send_ack()
                if accel:
                    self.comfort.add(topic, k, read_accel(data)[1])
            elif diag:
                for st in deserialize_message(data, DiagnosticArray).status:
                    status = T.diagnostic_status(st)
                    self.end.status(st.name, status, time.monotonic())

        return callback

    def step_reference(self, data):
        """The passive reference's tick of road sample `data` (CDR): its accel recorded, published
        and scored; its fault said once."""
        k, heights = self.read_road(data)
        reference, faulted = self.reference, self.reference.fault is not None
        y = reference.road_sample(k, heights, self.dt)
        if y is not None:
            accel = self.cdr.accel(y, k)
            self._send_own(self.passive_pub, T.PASSIVE_ACCEL, accel)
            self.comfort.add(T.PASSIVE_ACCEL, k, self.read_accel(accel)[1])
        elif reference.fault is not None and not faulted:
            self.get_logger().error(f"{self.get_fully_qualified_name()}: the passive reference: "
                                    f"{reference.fault['message']}; it ends at "
                                    f"t = {reference.fault['t']:.4f} s, the active run goes on (comparisons end there)")
            self.publish_diagnostics()

    def send_ack(self):
        k = self.acks.take()
        if k is not None:
            ack = Header()
            T.tick_stamp(ack.stamp, k, self.dt_ns)
            self._publish_own(self.ack_pub, T.RECORDER_ACK, ack)

    def _publish_own(self, pub, topic, msg):
        self._send_own(pub, topic, serialize(msg))  # the bytes DDS sends, for the bag as for the wire

    def _send_own(self, pub, topic, data):
        self.send(pub, topic, data)
        if not self.closed:
            now = time.time_ns()
            t = T.raw_stamp_ns(data) if self.sim_log else now  # each carries the tick's stamp
            self.bag.write(topic, data, t, now)
            if self.view:
                self.view.offer(topic, data, t)

    # ---------------------------------------------------------------- live metrics
    def publish_live(self):
        """Publish Jc and Ja so far; returns them."""
        jc, ja, last = self.comfort.values()
        t = max(last, 0) * self.dt
        arr = T.diagnostic_array("comfort", f"Jc {jc:.4f} Ja {ja:.4f} at t = {t:.3f} s",
                                 {"Jc": jc, "Ja": ja, "sim_time": t}, encode=repr)
        T.tick_stamp(arr.header.stamp, max(last, 0), self.dt_ns)
        self._publish_own(self.comfort_pub, T.COMFORT, arr)
        if self.view:
            active, passive = (self.comfort.acc[name][:, 0] for name in self.comfort.topics)
            self.view.offer_comfort(max(last, 0), self.dt, jc, ja, active, passive, self.comfort.warmup,
                                    max(last, 0) * self.dt_ns if self.sim_log else time.time_ns())
        return jc, ja

    def _after_set(self, parameters):
        super()._after_set(parameters)
        if any(p.name == "live_rate_hz" for p in parameters):  # accepted at run time: take effect
            self._live_timer.destroy()
            self._live_timer = self.housekeeping_timer(1.0 / self.param("live_rate_hz"), self.publish_live)

    # ---------------------------------------------------------------- end of run
    def on_timer(self):
        self.send_ack()  # the ticks recorded since the last acknowledgement, however few
        if self.closed:
            return
        complete = self.end.complete(self.bag.counts)
        if complete or self.end.timed_out(time.monotonic(), self.param("finish_timeout")):
            if not complete:
                missing = ", ".join(self.end.missing())
                self.get_logger().warning(f"closing the bag without the final status of {missing}")
            self.finish_run()

    def finish_run(self):
        jc, ja = self.publish_live()
        self.close()
        print(f"metrics: Jc = {jc:.6f}  Ja = {ja:.6f}  ({sum(self.bag.counts.values())} messages "
              f"in {self.param('out')})", flush=True)
        self.finish()
        self.done = True

    def close(self):
        if not self.closed:
            self.closed = True
            self.bag.update_metadata({"recorded": json.dumps(self.bag.counts),
                                      "published_by_recorder": json.dumps(self.published),
                                      "lost_nodes": json.dumps(self.lost)})
            if self.view:
                self.bag.update_metadata({"live_view": json.dumps(self.view.summary())})
            self.bag.close()
        if self.view:
            self.view.close()

    def status(self):
        message, values = "closed" if self.closed else "recording", {"recorded": self.bag.counts, "ack": self.acks.sent}
        fault = self.reference.fault
        if fault is None:
            return 0, message, values
        return 1, f"{message}; the passive reference ended at t = {fault['t']:.4f} s: {fault['message']}", \
            dict(values, reference_fault=fault)


def main(args=None):
    return main_for(Metrics, args)


if __name__ == "__main__":
    sys.exit(main())
