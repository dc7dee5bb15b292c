"""ROS 2 node `plant`: the 7-DOF car, one `Plant.step` per control tick.

Active plant (namespace /), the clock master: publishes the outputs at t_k (/body/odom,
/body/accel, /<c>/strut_state, /plant/corners) and /clock t_k, then steps to t_k+1 with the
commands of tick k and road sample k+1, when the gate says (`suspension_ros.lockstep`) and with
the commands the selector applies (`suspension_ros.command_selector`). A swap goes out on
/controller_swap stamped with the first tick of the new set, each fault change on /diagnostics.
The controller sets are those of the `graph` parameter and those that join while it runs
(`discover_sets`); a node lost (/lost_nodes, from the launcher) is no longer waited for.
Passive twin (`passive: true`, namespace /passive): valves closed, the same initial state (the
closed-loop equilibrium of `controller` on road sample 0), follows /clock, publishes body/accel.
"""

import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from suspension_controller import registry
from suspension_controller.closed_loop import closed_loop_equilibrium
from suspension_params import BOOL, FLOAT, INT, STR, Param
from suspension_plant import parameters as P
from suspension_plant.corners import CORNERS
from suspension_plant.plant import Plant, PlantFault
from suspension_ros import topics as T
from suspension_ros.command_selector import CommandSelector, parse_swaps, swap_ticks
from suspension_ros.fault_injection import FaultSpecError, parse_faults, received
from suspension_ros.lockstep import Done, Lockstep, Waiting
from suspension_ros.node_base import GraphNode, main_for

#: how often [s] of one tick's wait the plant says what it waits for (lockstep waits for a live
#: node however long it takes: this is how a stuck run shows why)
WAIT_SAY_S = 10.0
#: how often [s] the plant looks for controller sets that joined the running graph
SET_SCAN_S = 0.5
#: parameters settable at run time -> (the node's object, its attribute) they set
LIVE = {"command_timeout": ("gate", "command_timeout"), "input_timeout": ("gate", "input_timeout"),
        "missing_ticks_passive": ("selector", "missing_ticks_passive"),
        "command_stale_time": ("selector", "stale_time"), "plausible_flow_factor": ("selector", "plausible_factor")}


class PlantNode(GraphNode):
    SECTION = "plant"
    gate = selector = None  # the passive twin has no selector
    plant = None            # until road sample 0

    def extra_parameters(self, config):
        return (
            Param("controller", STR, "sliding", "", "controller whose closed-loop equilibrium is the initial state",
                  choices=registry.names()),
            Param("passive", BOOL, False, "", "passive twin: valves closed, follows /clock, publishes body/accel"),
            Param("realtime", BOOL, False, "", "pace to wall time instead of lockstep"),
            Param("command_timeout", FLOAT, 0.5, "s", "real time: wall time the end of the run waits for the "
                  "last commands (lockstep waits for a live node however long it takes)", min=1e-3, max=60.0,
                  read_only=False),
            Param("missing_ticks_passive", INT, 5, "", "ticks a lost node's corner holds its last command before "
                  "its valve is closed (u = 0)", min=1, max=1000000, read_only=False),
            Param("recorder_lag", INT, 20, "", "lockstep: ticks the recorder may lag behind (0: do not wait)",
                  min=0, max=400),
            Param("startup_timeout", FLOAT, 30.0, "s", "real time: wall time tick 0 waits for the first command "
                  "of every corner (nodes start, discover and load their code)", min=1e-3, max=600.0),
            Param("input_timeout", FLOAT, 0.0, "s", "wall time without road sample or recorder progress after "
                  "which the run fails (0: never; the launcher's evidence ends a run whose node died)", min=0.0,
                  max=3600.0, read_only=False),
            Param("controller_set", STR, "", "", "the controller set whose commands are applied ('': the set "
                  "under test, named by `controller`); set at run time: a swap at the next tick boundary",
                  read_only=False),
            Param("swap_at", STR, "", "", "scheduled swaps, ';'-separated T:SET (sim time [s], set name)"),
            Param("standby_lag", INT, 20, "", "lockstep: ticks a standby set may lag behind", min=1, max=400),
            Param("command_stale_time", FLOAT, 0.05, "s", "real time: age of the latest command after which a "
                  "corner is passive (steady clock)", min=1e-4, max=60.0, read_only=False),
            Param("plausible_flow_factor", FLOAT, 10.0, "", "a command beyond this times u_max (or NaN, infinite) "
                  "closes the valve", min=1.0, max=1e6, read_only=False),
            Param("faults", STR, "", "", "injected faults of received valve commands, ';'-separated specs "
                  "(suspension_ros.fault_injection)"),
        )

    def __init__(self, args=None, cli_args=None):
        super().__init__("plant", args, cli_args)
        self.is_passive, realtime = self.param("passive"), self.param("realtime") and not self.param("passive")
        rate, qos = self.config.shared["control_rate_hz"], T.tick_qos()
        n, self.msgs = int(round(self.param("duration") * rate)), T.Messages(T.period_ns(rate))
        self.corner_of = {}  # node fqn -> (set index, corner index) of the valve command it publishes
        self.accel_pub = self.graph_publisher(AccelStamped, T.BODY_ACCEL, qos)
        schedule, recorder_lag = (), None
        if self.is_passive:
            self.create_subscription(Clock, T.CLOCK, self.on_clock, T.clock_qos())
        else:
            self.clock_pub = self.graph_publisher(Clock, T.CLOCK, T.clock_qos())
            self.odom_pub = self.graph_publisher(Odometry, T.BODY_ODOM, qos)
            self.strut_pubs = [self.graph_publisher(JointState, f"{c}/{T.STRUT_STATE}", qos) for c in CORNERS]
            self.corners_pub = self.graph_publisher(JointState, T.PLANT_CORNERS, qos)
            schedule = self._command_inputs(n, 1.0 / rate, realtime)
            self.swap_pub = self.graph_publisher(DiagnosticArray, T.CONTROLLER_SWAP, T.status_qos())
            self.create_timer(SET_SCAN_S, self.discover_sets, clock=self.steady)
            if "/metrics" in self.graph and not realtime and self.param("recorder_lag") > 0:
                recorder_lag = self.param("recorder_lag")
                self.create_subscription(Header, T.RECORDER_ACK, self.on_ack, T.status_qos())
        self.create_subscription(JointState, T.ROAD, self.on_road, qos)
        self.lost = []  # "node: reason" of each lost node the plant heard of
        self._said = None  # (tick, multiple of WAIT_SAY_S) of the last "waiting for" said
        self.gate = Lockstep(n, 1.0 / rate, self.selector, schedule, realtime, recorder_lag,
                             startup_timeout=self.param("startup_timeout"),
                             command_timeout=self.param("command_timeout"),
                             input_timeout=self.param("input_timeout"), now=time.monotonic())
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
                plausible_factor=self.param("plausible_flow_factor"), standby_lag=self.param("standby_lag"))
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
            self.create_subscription(JointState, topic, lambda msg, j=j, i=i: self.on_command(j, i, msg), T.tick_qos())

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

    def on_road(self, msg):
        self.gate.road_sample(self.msgs.tick(msg), T.road_values(msg), time.monotonic())
        self.advance()

    def on_command(self, j, i, msg):
        k, flow, faults = self.msgs.tick(msg), T.valve_flow(msg), self.command_faults[j, i]
        if faults is not None:
            flow = float(faults.receive(k, (flow,))[0])
        self.gate.command(j, i, k, flow, time.monotonic())
        if not self.gate.realtime:
            self.advance()

    def on_ack(self, msg):
        self.gate.recorder_ack(T.stamp_tick(msg.stamp, self.msgs.dt_ns), time.monotonic())
        self.advance()

    def on_clock(self, msg):
        self.gate.clock_at(T.stamp_tick(msg.clock, self.msgs.dt_ns))
        self.advance()

    def _discovered(self):
        self.gate.heard(time.monotonic())  # the inputs' silence counts from here, not from start
        self.advance()

    def on_timer(self):
        if not self.ready or self.finished:
            return
        now = time.monotonic()
        self.gate.expire(now)
        silent = self.gate.silent(now)
        if silent:
            self.fail(f"{self.get_fully_qualified_name()}: no {silent} for {self.gate.input_timeout:g} s "
                      f"at t = {self.gate.k * self.gate.dt:.4f} s")
        self._say_waiting(now)
        self.advance()

    def _say_waiting(self, now):
        verdict, waited = self.gate.ready(now), now - self.gate.wait_since
        if not isinstance(verdict, Waiting) or waited < WAIT_SAY_S or not self.gate.started:
            return
        said = (self.gate.k, int(waited // WAIT_SAY_S))
        if said == self._said:
            return
        self._said = said
        node_of = {where: node for node, where in self.corner_of.items()}
        what = [f"commands of {', '.join(node_of[c] for c in verdict.corners)}" if on == "commands"
                else self.gate.describe(on) for on in verdict.on]
        self.get_logger().warning(f"t = {self.gate.k * self.gate.dt:.4f} s has waited {waited:.0f} s for "
                                  f"{'; '.join(what)}")

    # ---------------------------------------------------------------- ticks
    def advance(self):
        """Step every tick the gate lets through (in real time, after tick 0, the pacing timer does)."""
        if self.ready and self._paced is None:
            self._run()

    def _run(self):
        while not self.finished:
            now = time.monotonic()
            verdict = self.gate.ready(now)
            if isinstance(verdict, Waiting):
                return
            if isinstance(verdict, Done):
                self.gate.end(now)
                if self._paced is not None:
                    self._paced.cancel()
                self.finish()
            elif self.plant is None:
                self._start()
            else:
                self._step(now)
                if self.gate.realtime and self._paced is None:  # tick 0 had its commands: pace to wall time
                    self._paced = self.create_timer(self.gate.dt, self._run, clock=self.steady)
                    return

    def _start(self):
        road = self.gate.road[0]
        x0, f0, _ = closed_loop_equilibrium(self.config, self.param("controller"), road)
        self.plant = Plant(P.pack(self.config.shared), x0, f0, road[None], self.gate.dt,
                           self.config.nodes["plant"]["substeps"])
        self._say_refusals(self.gate.start(time.monotonic()))  # tick 0 waits from now, not from before the solve
        self.publish_outputs()

    def _step(self, now):
        commands, road = self.gate.take(now)
        self._say(commands)
        try:
            self.plant.step(np.array([commands.u]), road[None])
        except PlantFault as exc:
            self.fail(f"{self.get_fully_qualified_name()}: {exc}")
        self._say_refusals(self.gate.stepped(time.monotonic()))
        self.publish_outputs()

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
        y, k, msgs = self.plant.outputs[0], self.gate.k, self.msgs
        # the body controller's inputs first: its chain to the struts is the longest of the tick
        if not self.is_passive:
            self.send(*self.odom_pub, msgs.odometry(y, k))
        self.send(*self.accel_pub, msgs.accel(y, k))
        if not self.is_passive:
            for i, pub in enumerate(self.strut_pubs):
                self.send(*pub, msgs.strut_state(y, i, k))
            self.send(*self.corners_pub, msgs.plant_corners(y, k))
            self.send(*self.clock_pub, msgs.clock(k))

    # ---------------------------------------------------------------- run-time parameters and status
    def check_parameter_change(self, changes):
        name = changes.get("controller_set")
        if name is None or self.selector is None:
            return None
        return self.selector.refusal(name or self.selector.sets[0], self.gate.k, time.monotonic())

    def _after_set(self, parameters):
        super()._after_set(parameters)
        for p in parameters:
            if p.name in LIVE and getattr(self, LIVE[p.name][0]) is not None:
                setattr(getattr(self, LIVE[p.name][0]), LIVE[p.name][1], p.value)
            if p.name == "controller_set" and self.selector is not None:  # checked: from the tick not applied yet
                self.selector.swap(p.value or self.selector.sets[0], self.gate.k)
                self.advance()

    def status(self):
        k, dt = self.gate.k, self.gate.dt
        values = {"tick": k, "ticks": self.gate.n, "sim_time": k * dt,
                  "mode": "realtime" if self.gate.realtime else "lockstep"}
        if self.plant is not None:
            c = self.plant.counters[0]
            values.update(liftoff_time_s=c[0].tolist(), bump_stop_time_s=c[1].tolist(),
                          valve_saturated_ticks=[int(v) for v in c[2]], cavitation_time_s=c[3].tolist(),
                          static_force=self.plant.static_force[0].tolist())
        open_faults = [] if self.selector is None else self.selector.open_faults()
        values.update({} if self.selector is None else self.selector.status(), **self.gate.timing(time.monotonic()))
        if self.selector is not None:
            values.update(lost_nodes=self.lost)
        message = "; ".join(["finished" if self.finished else f"t = {k * dt:.3f} s"] + open_faults)
        return (1 if open_faults else 0), message, values


def main(args=None):
    return main_for(PlantNode, args)


if __name__ == "__main__":
    sys.exit(main())
