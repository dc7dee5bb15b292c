"""ROS 2 node `strut_controller`, one per corner (namespace /<c> for the set under test,
/<set>/<c> for a hot-standby set): the lower level. /<c>/strut_state (+ <set>/<c>/requested_force
when the controller has a body law) of tick k -> one `strut_law.step` of a law built for this
corner only -> <set>/<c>/valve_command stamped t_k.

Without its body controller the strut tracks the static force the body law requests at rest, not
zero, until requested forces come again. A tick waits for its requested force however long it
takes: the body is given up only on evidence that it is lost (/lost_nodes: its process exited,
it left the graph, its lifecycle left the active state), as the plant waits for its strut
controllers; it is back with a requested force of a tick it cannot have computed before it was
lost. A managed (lifecycle) node, see `controller_node.ControllerPlumbing`."""

import sys

import numpy as np
from rclpy.lifecycle import TransitionCallbackReturn
from sensor_msgs.msg import JointState

from suspension_controller import registry
from suspension_controller.closed_loop import rest_requests
from suspension_controller.settings import STRUT_SECTION
from suspension_params import STR, Param
from suspension_plant.corners import CORNERS
from suspension_ros import topics as T
from suspension_ros.controller_node import ControllerPlumbing, LawSwap, chosen_controller, lifecycle_params
from suspension_ros.node_base import LifecycleGraphNode, main_for
from suspension_ros.tick_cdr import TickCdr
from suspension_ros.tick_inputs import BodyPresence


class StrutController(ControllerPlumbing, LifecycleGraphNode):
    SECTION = STRUT_SECTION

    def extra_parameters(self, config):
        _, controller = chosen_controller(self, "strut_controller")
        ns = self.get_namespace().rstrip("/").rsplit("/", 1)[-1]
        return [controller,
                Param("corner", STR, ns if ns in CORNERS else "fr", "", "the corner this node serves "
                      "(default: the last part of its namespace)", choices=CORNERS)] + lifecycle_params()

    def __init__(self, args=None, cli_args=None):
        super().__init__("strut_controller", args, cli_args)
        rate = self.config.shared["control_rate_hz"]
        self.n = int(round(self.param("duration") * rate))
        self.msgs = TickCdr(T.period_ns(rate))
        self.corner = self.param("corner")
        self.index = CORNERS.index(self.corner)
        self.make = lambda spec, model, s: spec.make_strut_law(model, s, 1.0 / rate, (self.index,))  # noqa: E731
        self.swap = LawSwap(self, STRUT_SECTION, self.make)
        self.has_request = registry.get(self.param("controller")).body_law is not None
        prefix = self.get_namespace().rstrip("/")
        prefix = prefix[:-len(f"/{self.corner}")] if prefix.endswith(f"/{self.corner}") else prefix
        qos = T.tick_qos()
        self.pub = self.graph_publisher(JointState, prefix + T.corner_topic(self.corner, T.VALVE_COMMAND), qos,
                                        lifecycle=True)
        state_topic = T.corner_topic(self.corner, T.STRUT_STATE)
        request_topic = prefix + T.corner_topic(self.corner, T.REQUESTED_FORCE) if self.has_request else None
        read_state, read_request = self.msgs.reader("strut_state"), self.msgs.reader("requested_force")
        self.create_subscription(JointState, state_topic, lambda data: self.on_input(0, *read_state(data)), qos,
                                 raw=True)
        if self.has_request:
            self.create_subscription(JointState, request_topic, lambda data: self.on_input(1, *read_request(data)),
                                     qos, raw=True)
        self.body_lost = False   # ticks are computed with the static force
        self.body = BodyPresence()
        self.state_tick = -1     # the latest strut state received
        self.static_ticks = 0
        self.request_tick = -1  # the latest tick computed with the body controller's request
        self._static = None
        self.start_inputs((state_topic, request_topic), needed=self.has_request)
        if self.has_request:
            self.body_node = next(t.publisher for t in T.topics(self.graph) if t.name == request_topic)
            self.watch_lost(self.on_lost)

    def on_configure(self, state):
        result = super().on_configure(state)
        if result == TransitionCallbackReturn.SUCCESS and self.has_request and self._static is None:
            # the failsafe's force is ready before it is needed: found at the time of a body
            # failure (a closed-loop equilibrium, up to a second under load) it came too late
            # for the plant, which then gave the corner up as well
            self._static = (np.array([[rest_requests(self.config, self.param("controller"))[self.index]]]),
                            np.zeros((1, 1)))
        return result

    def requested(self, k, request):
        """(F_r, F_r') (1, 1) of tick k: the body controller's, or the static one without it."""
        if not self.has_request:
            return None, None
        if request is None:
            if not self.body_lost:
                self.body_lost = True
                self.get_logger().warning(f"no requested force at t = {k * self.msgs.dt_ns * 1e-9:.4f} s: "
                                          "holding the static force")
                self.publish_diagnostics()
            self.static_ticks += 1
            return self._static
        if self.body.waited_for:
            self.body_back()
        self.request_tick = k
        values = self.received_values(1, k, request)
        return values[:1].reshape(1, 1), values[1:].reshape(1, 1)

    def on_lost(self, node, event, reason):
        if node != self.body_node or not self.body.lost(self.state_tick, self.inputs.released):
            return
        self.get_logger().warning(f"{node} lost ({reason}): ticks no longer wait for its requested force")
        self.process()

    def on_input(self, slot, k, values):
        if slot == 0:
            self.state_tick = max(self.state_tick, k)
        else:
            self.body.request(k)
        super().on_input(slot, k, values)

    def late_second_input(self, k):
        if self.body.waited_for:
            self.body_back()

    def body_back(self):
        if self.body_lost:  # the body controller speaks again: wait for it from the next tick on
            self.body_lost = False
            self.get_logger().info("requested forces are back")
            self.publish_diagnostics()

    def process(self):
        if not (self.ready and self.computing):
            return
        for k, state, request in self.inputs.complete(without_second=not self.body.waited_for):
            strut = T.strut_measurement(self.received_values(0, k, state), self.index)
            force, rate = self.requested(k, request)
            self.law = self.swap.take(self.law)
            u = self.law.step(strut, force, rate)
            self.send(*self.pub, self.msgs.valve_command(u[0, 0], k))
            if k >= self.n:
                self.finish()

    def status(self):
        level, message, values = super().status()
        values.update(static_force_ticks=self.static_ticks, body_lost=self.body_lost,
                      request_tick=self.request_tick)
        if self.body_lost and level == 0:
            level, message = 1, "no requested force: holding the static force"
        return level, message, values


def main(args=None):
    return main_for(StrutController, args)


if __name__ == "__main__":
    sys.exit(main())
