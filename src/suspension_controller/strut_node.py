"""ROS 2 node `strut_controller`, one per corner (namespace /fr, /fl, /rl or /rr): the lower level.
<c>/strut_state (+ <c>/requested_force when the controller has a body law) of tick k -> one
`strut_law.step` of a law built for this corner only -> <c>/valve_command stamped t_k."""

import sys

from suspension_plant.corners import CORNERS
from suspension_sil import topics as T
from suspension_sil.rosnode import GraphNode, LocalParam, main_for

from . import registry
from ._node_settings import ControllerPlumbing, LawSwap, build_law, chosen_controller, setting_params
from .settings import STRUT_SECTION


def _node_class():
    from sensor_msgs.msg import JointState

    class StrutController(ControllerPlumbing, GraphNode()):
        SECTION = STRUT_SECTION

        def extra_parameters(self, config):
            name, controller = chosen_controller(self, "strut_controller")
            ns = self.get_namespace().strip("/")
            return [controller,
                    LocalParam("corner", ns if ns in CORNERS else "fr", "the corner this node serves "
                               "(default: its namespace)", choices=CORNERS),
                    LocalParam("duration", 10.0, "simulated time of the run [s]", low=1e-6),
                    LocalParam("graph", T.node_keys(), "fully qualified names of the graph's nodes")] \
                + setting_params(registry.get(name), STRUT_SECTION, config)

        def __init__(self, args=None, cli_args=None):
            super().__init__("strut_controller", args, cli_args)
            rate = self.config.shared["control_rate_hz"]
            self.n = int(round(self.param("duration") * rate))
            self.msgs = T.Messages(T.period_ns(rate))
            self.corner = self.param("corner")
            self.index = CORNERS.index(self.corner)
            make = lambda spec, model, s: spec.make_strut_law(model, s, 1.0 / rate, (self.index,))  # noqa: E731
            self.spec, self.law = build_law(self, STRUT_SECTION, make)
            self.swap = LawSwap(self, STRUT_SECTION, make)
            self.has_request = self.spec.body_law is not None
            qos = T.tick_qos()
            self.topic = T.corner_topic(self.corner, T.VALVE_COMMAND)
            self.pub = self.create_publisher(JointState, self.topic, qos)
            self.wanted = T.subscriber_count(self.topic, self.param("graph"))
            self.create_subscription(JointState, T.corner_topic(self.corner, T.STRUT_STATE),
                                     lambda m: self.on_input(0, m), qos)
            if self.has_request:
                self.create_subscription(JointState, T.corner_topic(self.corner, T.REQUESTED_FORCE),
                                         lambda m: self.on_input(1, m), qos)
            self.start_inputs(needed=self.has_request)

        def publishers_matched(self):
            return self.matched([(self.pub, self.wanted)])

        def process(self):
            for k, state, request in self.inputs.complete():
                strut = T.strut_measurement(state, self.index)
                force, rate = T.requested(request) if self.has_request else (None, None)
                self.law = self.swap.take(self.law)
                u = self.law.step(strut, force, rate)
                self.send(self.pub, self.topic, self.msgs.valve_command(u[0, 0], k))
                if k >= self.n:
                    self.finish()

    return StrutController


def main(args=None):
    return main_for(_node_class(), args)


if __name__ == "__main__":
    sys.exit(main())
