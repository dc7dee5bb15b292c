"""ROS 2 node `plant`: the 7-DOF car, one `Plant.step` per control tick.

Active plant (namespace /): the clock master. It publishes the outputs at t_k (/body/odom,
/body/accel, /<c>/strut_state, /plant/corners) and /clock t_k, then steps to t_k+1 with the
valve commands stamped t_k held over the period and the road moving to sample k+1.

Lockstep (default): it steps when it holds (1) the command stamped t_k of every corner that is
not passive, (2) road sample k+1, (3) an acknowledgement from the recorder of tick k - recorder_lag
or later. A corner whose command does not come within `command_timeout` [s] holds its last
command for that tick; after `missing_ticks_passive` such ticks in a row its valve is closed
(u = 0) and it is no longer waited for until it speaks again. Each outage is a fault interval.

Real time (`realtime: true`): the plant steps on a steady-clock timer at the control period with
the latest commands, counting late and missing commands, jitter and deadline misses.

Passive twin (`passive: true`, namespace /passive): valves closed (u = 0), same initial state
as the active plant (the closed-loop equilibrium of `controller` on the first road sample),
steps to t_k+1 once /clock has reached t_k+1 and the road sample is there; publishes what the
metrics need (body/accel).
"""

import json
import sys
import time

import numpy as np

from suspension_sil import topics as T
from suspension_sil.rosnode import GraphNode, LocalParam, main_for

from . import parameters as P
from .corners import CORNERS
from .plant import Plant, PlantFault


def _node_class():
    from geometry_msgs.msg import AccelStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    from suspension_controller import registry

    class PlantNode(GraphNode()):
        SECTION = "plant"

        def extra_parameters(self, config):
            return (
                LocalParam("controller", "sliding", "controller whose closed-loop equilibrium is the initial state",
                           choices=registry.names()),
                LocalParam("passive", False, "passive twin: valves closed, follows /clock, publishes body/accel"),
                LocalParam("realtime", False, "pace to wall time instead of lockstep"),
                LocalParam("duration", 10.0, "simulated time of the run [s]", low=1e-6),
                LocalParam("command_timeout", 0.5, "lockstep: wall time to wait for a command before holding "
                           "the last one [s]", low=1e-3, high=60.0, read_only=False),
                LocalParam("missing_ticks_passive", 5, "missing ticks in a row after which a corner's valve is "
                           "closed (u = 0) and it is no longer waited for [-]", low=1, high=1000000, read_only=False),
                LocalParam("recorder_lag", 20, "lockstep: ticks the recorder may lag behind (0: do not wait) [-]",
                           low=0, high=400),
                LocalParam("startup_timeout", 30.0, "lockstep: wall time tick 0 waits for the first command of "
                           "every corner (nodes start, discover and load their code) [s]", low=1e-3, high=600.0),
                LocalParam("input_timeout", 10.0, "wall time without road sample or recorder progress after "
                           "which the run fails [s]", low=0.1, high=3600.0, read_only=False),
                LocalParam("graph", T.node_keys(), "fully qualified names of the graph's nodes"),
            )

        def __init__(self, args=None, cli_args=None):
            super().__init__("plant", args, cli_args)
            cfg = self.config
            self.is_passive = self.param("passive")
            self.realtime = self.param("realtime") and not self.is_passive
            self.rate = cfg.shared["control_rate_hz"]
            self.dt = 1.0 / self.rate
            self.dt_ns = T.period_ns(self.rate)
            self.n = int(round(self.param("duration") * self.rate))
            self.msgs = T.Messages(self.dt_ns)
            graph = self.param("graph")
            ns = self.get_namespace()
            qos = T.tick_qos()
            self.pubs = {}

            def pub(cls, name, q=qos):
                p = self.create_publisher(cls, name, q)
                full = name if name.startswith("/") else T.absolute(ns, name)
                self.pubs[full] = (p, T.subscriber_count(full, graph))
                return p, full

            self.accel_pub = pub(AccelStamped, T.BODY_ACCEL)
            if not self.is_passive:
                self.clock_pub = pub(Clock, T.CLOCK, T.clock_qos())
                self.odom_pub = pub(Odometry, T.BODY_ODOM)
                self.strut_pubs = [pub(JointState, f"{c}/{T.STRUT_STATE}") for c in CORNERS]
                self.corners_pub = pub(JointState, T.PLANT_CORNERS)
                for i, c in enumerate(CORNERS):
                    self.create_subscription(JointState, f"{c}/{T.VALVE_COMMAND}",
                                             lambda msg, i=i: self.on_command(i, msg), qos)
                self.wait_recorder = "/metrics" in graph and not self.realtime and self.param("recorder_lag") > 0
                if self.wait_recorder:
                    self.create_subscription(Header, T.RECORDER_ACK, self.on_ack, T.status_qos())
            else:
                self.wait_recorder = False
                self.create_subscription(Clock, T.CLOCK, self.on_clock, T.clock_qos())
            self.create_subscription(JointState, T.ROAD, self.on_road, qos)
            self.road = {}
            self.plant = None
            self.k = 0
            self.clock_tick = -1
            self.acked = -1
            self.cmd_tick = [-1] * 4
            self.cmd_flow = [0.0] * 4      # last command received (held on a missing tick)
            self.received = {c: 0 for c in CORNERS}
            self.missing = [0] * 4
            self.corner_passive = [False] * 4
            self.open_fault = [None] * 4
            self.faults = []
            self.late = [0] * 4
            self.missed = [0] * 4
            self.wait_since = time.monotonic()
            self.input_since = time.monotonic()
            self.timed_out = False
            self.jitter = []
            self.deadline_misses = 0
            self.wall_start = self.wall_end = None
            self.static_force = None
            self._u = np.zeros((1, 4))
            self.ready = False
            self._timer = self.create_timer(0.005, self.on_timer, clock=self.steady)
            self._rt_timer = None

        # ---------------------------------------------------------------- inputs
        def on_road(self, msg):
            self.road[self.msgs.tick(msg)] = np.array(msg.position, dtype=float)
            self.input_since = time.monotonic()
            self.advance()

        def on_command(self, i, msg):
            k = self.msgs.tick(msg)
            self.received[CORNERS[i]] += 1
            if k > self.cmd_tick[i]:
                self.cmd_tick[i] = k
                self.cmd_flow[i] = T.valve_flow(msg)
            if self.plant is not None and k < self.k:
                self.late[i] += 1
            if self.corner_passive[i]:  # it speaks again: waited for from now on
                self.corner_passive[i] = False
                self.missing[i] = 0
                self._close_fault(i)
            if not self.realtime:
                self.advance()

        def on_ack(self, msg):
            self.acked = max(self.acked, T.stamp_tick(msg.stamp, self.dt_ns))
            self.input_since = time.monotonic()
            self.advance()

        def on_clock(self, msg):
            self.clock_tick = max(self.clock_tick, T.stamp_tick(msg.clock, self.dt_ns))
            self.advance()

        def on_timer(self):
            if not self.ready:
                if self.matched(self.pubs.values()):
                    self.ready = True
                self.advance()
                return
            if self.plant is None or self.finished:
                if not self.finished and self.plant is None and 0 not in self.road:
                    self._check_input("road sample 0 (is road_generator running?)")
                return
            now = time.monotonic()
            timeout = self.param("startup_timeout" if self.k == 0 else "command_timeout")
            if not self.is_passive and now - self.wait_since > timeout:
                self.timed_out = True
            waiting_on = self.waiting_on()
            if waiting_on and waiting_on != "commands":
                self._check_input(waiting_on)
            self.advance()

        def _check_input(self, what):
            if time.monotonic() - self.input_since > self.param("input_timeout"):
                self.fail(f"{self.get_fully_qualified_name()}: no {what} for {self.param('input_timeout'):g} s "
                          f"at t = {self.k * self.dt:.4f} s")

        # ---------------------------------------------------------------- ticks
        def waiting_on(self):
            """What tick k still waits for (None if it can step)."""
            k = self.k
            if k + 1 not in self.road:
                return f"road sample {k + 1} (is road_generator running?)"
            if self.is_passive:
                return None if self.clock_tick >= k + 1 else "clock"
            if self.wait_recorder and self.acked < k - self.param("recorder_lag"):
                return f"recorder acknowledgement of t = {(k - self.param('recorder_lag')) * self.dt:.4f} s " \
                       "(is metrics running?)"
            if not self.realtime and not self.timed_out and self._missing_corners():
                return "commands"
            return None

        def _missing_corners(self):
            return [i for i in range(4) if not self.corner_passive[i] and self.cmd_tick[i] != self.k]

        def advance(self):
            if not self.ready or self.finished:
                return
            if self.plant is None:
                if 0 not in self.road:
                    return
                self.start()
            if self.realtime and self._rt_timer is not None:
                return
            while not self.finished:
                if self.k >= self.n:
                    self._maybe_finish()
                    return
                if self.waiting_on() is not None:
                    return
                if self.realtime:  # tick 0 waited for its commands (or the timeout): now pace to wall time
                    self._commands()
                    self._step()
                    self.wall_start = time.monotonic() - self.dt
                    self._rt_timer = self.create_timer(self.dt, self.on_realtime_tick, clock=self.steady)
                    return
                self._commands()
                self._step()

        def start(self):
            from suspension_sil.simulate import closed_loop_equilibrium
            x0, f0, _ = closed_loop_equilibrium(self.config, self.param("controller"), self.road[0])
            self.static_force = f0
            self.plant = Plant(P.pack(self.config.shared), x0, f0, self.road[0][None], self.dt,
                               self.config.nodes["plant"]["substeps"])
            self.wall_start = self.wait_since = time.monotonic()
            self.publish_outputs()

        def _commands(self):
            """The valve commands (1, 4) held over [t_k, t_k+1], with the fault bookkeeping."""
            u = self._u
            if self.is_passive:
                return u
            k = self.k
            for i in range(4):
                if self.corner_passive[i]:
                    u[0, i] = 0.0
                    self.open_fault[i]["end"] = k * self.dt
                elif self.cmd_tick[i] == k:
                    u[0, i] = self.cmd_flow[i]
                    if self.missing[i]:
                        self.missing[i] = 0
                        self._close_fault(i)
                else:
                    self.missed[i] += 1
                    self.missing[i] += 1
                    if self.missing[i] > self.param("missing_ticks_passive"):
                        self._close_fault(i)
                        self.corner_passive[i] = True
                        self._open_fault(i, "passive")
                        u[0, i] = 0.0
                    else:
                        if self.open_fault[i] is None:
                            self._open_fault(i, "held")
                        self.open_fault[i]["end"] = k * self.dt
                        u[0, i] = self.cmd_flow[i]
            return u

        def _open_fault(self, i, kind):
            t = self.k * self.dt
            self.open_fault[i] = {"corner": CORNERS[i], "kind": kind, "start": t, "end": t}
            self.faults.append(self.open_fault[i])
            self.get_logger().warning(f"corner {CORNERS[i]}: {kind} from t = {t:.4f} s")

        def _close_fault(self, i):
            self.open_fault[i] = None

        def _step(self):
            k = self.k
            try:
                self.plant.step(self._u, self.road[k + 1][None])
            except PlantFault as exc:
                self.fail(f"{self.get_fully_qualified_name()}: {exc}")
            self.road.pop(k, None)
            self.k = k + 1
            self.timed_out = False
            self.wait_since = time.monotonic()
            self.publish_outputs()

        def publish_outputs(self):
            y, k, msgs = self.plant.outputs[0], self.k, self.msgs
            ns = self.get_namespace()
            # the body controller's inputs first: its chain to the struts is the longest of the tick
            if not self.is_passive:
                self.send(*self.odom_pub, msgs.odometry(y, k))
            self.send(*self.accel_pub, msgs.accel(y, k))
            if self.is_passive:
                return
            for i, pub in enumerate(self.strut_pubs):
                self.send(*pub, msgs.strut_state(y, i, k))
            self.send(*self.corners_pub, msgs.plant_corners(y, k))
            self.send(*self.clock_pub, msgs.clock(k))
            del ns

        def on_realtime_tick(self):
            if self.finished or self.k >= self.n:
                self._maybe_finish()
                return
            now = time.monotonic()
            due = self.wall_start + (self.k + 1) * self.dt
            if self.k + 1 not in self.road:
                return  # the road is late: try at the next timer tick
            late = now - due
            self.jitter.append(late)
            if late > self.dt:
                self.deadline_misses += 1
            self._commands()
            self._step()

        def _maybe_finish(self):
            if self.finished:
                return
            if not self.is_passive:
                if self.realtime and time.monotonic() - self.wait_since < self.param("command_timeout") \
                        and self._missing_corners():
                    return
                if not self.realtime and self._missing_corners() and not self.timed_out:
                    return
                if self.wait_recorder and self.acked < self.n:
                    return
            self.wall_end = time.monotonic()
            if self._rt_timer is not None:
                self._rt_timer.cancel()
            self.finish()

        # ---------------------------------------------------------------- status
        def status(self):
            values = {"tick": self.k, "ticks": self.n, "sim_time": self.k * self.dt,
                      "mode": "realtime" if self.realtime else "lockstep"}
            if self.plant is not None:
                c = self.plant.counters[0]
                values.update(liftoff_time_s=c[0].tolist(), bump_stop_time_s=c[1].tolist(),
                              valve_saturated_ticks=[int(v) for v in c[2]],
                              static_force=np.asarray(self.static_force).ravel().tolist())
            if not self.is_passive:
                values.update(received=self.received, faults=self.faults, missed_commands=dict(zip(CORNERS, self.missed)),
                              late_commands=dict(zip(CORNERS, self.late)))
            if self.wall_start is not None:
                wall = (self.wall_end or time.monotonic()) - self.wall_start
                values["wall_time_s"] = wall
                values["real_time_factor"] = (self.k * self.dt / wall) if wall > 0 else None
            if self.realtime and self.jitter:
                j = np.abs(np.array(self.jitter))
                values.update(jitter_mean_s=float(np.mean(j)), jitter_p99_s=float(np.percentile(j, 99)),
                              jitter_max_s=float(np.max(j)), deadline_misses=self.deadline_misses)
            level = 1 if self.faults else 0
            msg = "finished" if self.finished else f"t = {self.k * self.dt:.3f} s"
            return level, msg, values

    return PlantNode


def main(args=None):
    return main_for(_node_class(), args)


if __name__ == "__main__":
    sys.exit(main())
