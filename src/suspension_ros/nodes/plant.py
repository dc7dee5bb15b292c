"""ROS 2 node `plant`: the 7-DOF car, one `Plant.step` per control tick.

Active plant (namespace /), the clock master: publishes the outputs at t_k (/body/odom,
/body/accel, /<c>/strut_state, /plant/corners) and /clock t_k, then steps to t_k+1 with the
commands of tick k and road sample k+1, when the gate says (`suspension_ros.lockstep`) and with
the commands the selector applies (`suspension_ros.command_selector`). A swap goes out on
/controller_swap stamped with the first tick of the new set, each fault change on /diagnostics.
The controller sets are those of the `graph` parameter and those that join while it runs
(`discover_sets`); a node lost (/lost_nodes, from the launcher) is no longer waited for.
The passive reference is not a plant process: the recorder steps it (`plant_run.PassiveReference`).
"""

import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from suspension_controller import registry
from suspension_plant.corners import CORNERS
from suspension_plant.plant import PlantFault
from suspension_ros import topics as T
from suspension_ros.command_selector import CommandSelector, parse_swaps, swap_ticks
from suspension_ros.fault_injection import FaultSpecError, parse_faults, received
from suspension_ros.lockstep import Lockstep
from suspension_ros.node_base import GraphNode, main_for
from suspension_ros.plant_run import LIVE, Applied, Finished, PlantRun, run_parameters
from suspension_ros.tick_cdr import TickCdr

#: how often [s] the plant looks for controller sets that joined the running graph
SET_SCAN_S = 0.5



class PlantNode(GraphNode):
    SECTION = "plant"

    def extra_parameters(self, config):
        return run_parameters(registry.names())

    def __init__(self, args=None, cli_args=None):
        super().__init__("plant", args, cli_args)
        realtime = self.param("realtime")
        rate, qos = self.config.shared["control_rate_hz"], T.tick_qos()
        n, self.msgs = int(round(self.param("duration") * rate)), T.Messages(T.period_ns(rate))
        self.cdr = TickCdr(self.msgs.dt_ns)  # the per-tick messages, as bytes
        self.read_road, self.read_command = self.cdr.reader("road"), self.cdr.reader("valve_command")
        self.corner_of = {}  # node fqn -> (set index, corner index) of the valve command it publishes
        self.accel_pub = self.graph_publisher(AccelStamped, T.BODY_ACCEL, qos)
        recorder_lag = None
        self.clock_pub = self.graph_publisher(Clock, T.CLOCK, T.clock_qos())
        self.odom_pub = self.graph_publisher(Odometry, T.BODY_ODOM, qos)
        self.strut_pubs = [self.graph_publisher(JointState, f"{c}/{T.STRUT_STATE}", qos) for c in CORNERS]
        self.corners_pub = self.graph_publisher(JointState, T.PLANT_CORNERS, qos)
        schedule = self._command_inputs(n, 1.0 / rate, realtime)
        self.swap_pub = self.graph_publisher(DiagnosticArray, T.CONTROLLER_SWAP, T.status_qos())
        self.housekeeping_timer(SET_SCAN_S, self.discover_sets)
        if "/metrics" in self.graph and not realtime and self.param("recorder_lag") > 0:
            recorder_lag = self.param("recorder_lag")
            self.create_subscription(Header, T.RECORDER_ACK, self.on_ack, T.status_qos())
        self.create_subscription(JointState, T.ROAD, lambda data: self.on_road(*self.read_road(data)), qos, raw=True)
        self.lost = []  # "node: reason" of each lost node the plant heard of
        self.gate = Lockstep(n, 1.0 / rate, self.selector, schedule, realtime, recorder_lag,
                             startup_timeout=self.param("startup_timeout"),
                             command_timeout=self.param("command_timeout"),
                             input_timeout=self.param("input_timeout"), now=time.monotonic())
        self.run = PlantRun(self.config, self.param("controller"), self.config.nodes["plant"]["substeps"], self.gate)
        self._paced = None  # real time: the timer that steps the ticks after tick 0
        self.open_when_discovered(self._discovered, 0.005)
        self.create_timer(0.005, self.on_timer, clock=self.steady)

    def _command_inputs(self, n, dt, realtime):
        """The selector of the graph's controller sets and their command subscriptions; returns the
        swap schedule."""
        sets = T.controller_sets(self.graph)
        names = [self.param("controller")] + [prefix.strip("/") for prefix, _ in sets[1:]]
        try:
            specs = parse_faults(self.param("faults"))
            self.selector = CommandSelector(
                names, self.param("controller_set") or names[0], dt, self.config.shared["valve.max_flow"], realtime,
                missing_ticks_passive=self.param("missing_ticks_passive"), stale_time=self.param("command_stale_time"),
                plausible_factor=self.param("plausible_flow_factor"), standby_lag=self.param("standby_lag"),
                standby_from_start=self.param("standby_from_start"))
            schedule = swap_ticks(parse_swaps(self.param("swap_at")), names, dt, n)
        except (FaultSpecError, ValueError) as exc:
            raise SystemExit(f"{self.get_fully_qualified_name()}: {exc}") from None
        self.command_faults, self.fault_specs, self.n = {}, specs, n
        table = {t.name: t.publisher for t in T.topics(self.graph)}
        for j, (prefix, _) in enumerate(sets):
            self._listen(j, [(prefix + T.corner_topic(c, T.VALVE_COMMAND),
                              table[prefix + T.corner_topic(c, T.VALVE_COMMAND)]) for c in CORNERS])
        self.watch_lost(self.on_lost)
        return schedule

    def _listen(self, j, topics):
        """Subscribe to the valve commands of set j: [(topic, its node) per corner]."""
        for i, (topic, node) in enumerate(topics):
            self.command_faults[j, i] = received(self.fault_specs, topic, self.n)
            self.corner_of[node] = (j, i)
            self.create_subscription(JointState, topic, lambda data, j=j, i=i: self.on_command(
                j, i, *self.read_command(data)), T.tick_qos(), raw=True)

    def discover_sets(self):
        """Controller sets that joined the running graph (their four valve commands have appeared):
        standbys from now on, selectable once they keep up (`swap --to NAME`)."""
        topics = {name for name, _ in self.get_topic_names_and_types()}
        for name in T.runtime_sets(topics, self.graph, self.selector.sets):
            j = self.selector.add_set(name)
            self._listen(j, [(T.set_topic(name, c, T.VALVE_COMMAND), node)
                             for c, node in zip(CORNERS, T.set_node_names(f"/{name}", False))])
            self.get_logger().info(f"controller set {name} joined the graph at t = {self.gate.k * self.gate.dt:.4f} s")
            self.publish_diagnostics()

    # ---------------------------------------------------------------- inputs
    def on_lost(self, node, event, reason):
        """Evidence that `node` is lost: its corner is no longer waited for (held, then passive)."""
        where = self.corner_of.get(node)
        if where is None:
            return
        self.lost.append(f"{node}: {reason}")
        j, i = where
        self.get_logger().warning(f"{node} lost at t = {self.gate.k * self.gate.dt:.4f} s ({reason}): "
                                  f"corner {CORNERS[i]} of set {self.selector.sets[j]} is no longer waited for")
        self.gate.lose(j, i)
        self.publish_diagnostics()
        self.advance()

    def on_road(self, k, heights):
        self.gate.road_sample(k, heights, time.monotonic())
        self.advance()

    def on_command(self, j, i, k, flow):
        faults = self.command_faults[j, i]
        if faults is not None:
            flow = float(faults.receive(k, (flow,))[0])
        self.gate.command(j, i, k, flow, time.monotonic())
        if not self.gate.realtime:
            self.advance()

    def on_ack(self, msg):
        self.gate.recorder_ack(T.stamp_tick(msg.stamp, self.msgs.dt_ns), time.monotonic())
        self.advance()

    def _discovered(self):
        self.gate.heard(time.monotonic())  # the inputs' silence counts from here, not from start
        self.advance()

    def on_timer(self):
        if not self.ready or self.finished:
            return
        silent, waiting = self.run.look(time.monotonic(), self._nodes_of)
        if silent:
            self.fail(f"{self.get_fully_qualified_name()}: no {silent} for {self.gate.input_timeout:g} s "
                      f"at t = {self.gate.k * self.gate.dt:.4f} s")
        if waiting:
            self.get_logger().warning(waiting)
        self.advance()

    def _nodes_of(self, corners):
        node_of = {where: node for node, where in self.corner_of.items()}
        return [node_of[c] for c in corners]

    # ---------------------------------------------------------------- ticks
    def advance(self):
        """Step every tick the gate lets through (in real time, after tick 0, the pacing timer does)."""
        if self.ready and self._paced is None:
            self._run()

    def _run(self):
        try:
            for event in self.run.ticks(time.monotonic):
                if isinstance(event, Finished):
                    if self._paced is not None:
                        self._paced.cancel()
                    self.finish()
                elif isinstance(event, Applied):
                    self._say(event.commands)
                else:
                    self._say_refusals(event.refusals)
                    self.publish_outputs()
                    if self.gate.realtime and self.gate.k > 0 and self._paced is None:
                        # tick 0 had its commands: pace to wall time
                        self._paced = self.create_timer(self.gate.dt, self._run, clock=self.steady)
                        return
        except PlantFault as exc:
            self.fail(f"{self.get_fully_qualified_name()}: {exc}")

    def _say(self, commands):
        event = commands.swap
        if event is not None:
            self.get_logger().info(f"swap {event['from']} -> {event['to']} at t = {event['t']:.4f} s")
            self.send(*self.swap_pub, self.msgs.swap(self.get_fully_qualified_name(), event))
            self.publish_diagnostics()
        self._say_refusals(commands.refusals)
        if commands.fault_changes:
            for fault in self.selector.open_faults():
                self.get_logger().warning(fault)
            self.publish_diagnostics()

    def _say_refusals(self, refusals):
        for r in refusals:
            self.get_logger().error(f"scheduled swap to {r['to']} at t = {r['t']:.4f} s refused: {r['reason']}")
        if refusals:
            self.publish_diagnostics()

    def publish_outputs(self):
        y, k, msgs = self.run.plant.outputs[0], self.gate.k, self.cdr
        # the body controller's inputs first: its chain to the struts is the longest of the tick
        self.send(*self.odom_pub, msgs.odometry(y, k))
        self.send(*self.accel_pub, msgs.accel(y, k))
        for i, pub in enumerate(self.strut_pubs):
            self.send(*pub, msgs.strut_state(y, i, k))
        self.send(*self.corners_pub, msgs.plant_corners(y, k))
        self.send(*self.clock_pub, msgs.clock(k))

    # ---------------------------------------------------------------- run-time parameters and status
    def check_parameter_change(self, changes):
        name = changes.get("controller_set")
        if name is None:
            return None
        return self.selector.refusal(name or self.selector.sets[0], self.gate.k, time.monotonic())

    def _after_set(self, parameters):
        super()._after_set(parameters)
        for p in parameters:
            if p.name in LIVE and getattr(self, LIVE[p.name][0], None) is not None:
                setattr(getattr(self, LIVE[p.name][0]), LIVE[p.name][1], p.value)
            if p.name == "controller_set":  # checked: from the tick not applied yet
                self.selector.swap(p.value or self.selector.sets[0], self.gate.k)
                self.advance()

    def status(self):
        k, dt = self.gate.k, self.gate.dt
        values = self.run.status(time.monotonic())
        open_faults = self.selector.open_faults()
        values.update(lost_nodes=self.lost)
        message = "; ".join(["finished" if self.finished else f"t = {k * dt:.3f} s"] + open_faults)
        return (1 if open_faults else 0), message, values


def main(args=None):
    return main_for(PlantNode, args)


if __name__ == "__main__":
    sys.exit(main())
