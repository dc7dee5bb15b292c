"""ROS 2 node `body_controller`: the upper level. /body/odom + /body/accel of tick k -> one
`body_law.step` -> <set>/<c>/requested_force (F_r, F_r') for each corner, stamped t_k.

A managed (lifecycle) node; in the root namespace for the set under test, in /<set> for a
hot-standby set (its requested forces then go to that set's strut controllers only)."""

import sys

import numpy as np
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from suspension_controller import registry
from suspension_controller.settings import BODY_SECTION
from suspension_ros import topics as T
from suspension_ros.controller_node import ControllerPlumbing, LawSwap, chosen_controller, lifecycle_params
from suspension_ros.node_base import LifecycleGraphNode, main_for
from suspension_ros.tick_cdr import TickCdr


class BodyController(ControllerPlumbing, LifecycleGraphNode):
    SECTION = BODY_SECTION
    USES_REST = False  # its law starts from its first measurement (the struts keep the rest requests)

    def extra_parameters(self, config):
        name, controller = chosen_controller(self, "body_controller")
        spec = registry.get(name)
        if spec.body_law is None:
            raise SystemExit(f"body_controller: controller {name!r} has no body law (do not start this node)")
        return [controller] + lifecycle_params()

    def __init__(self, args=None, cli_args=None):
        super().__init__("body_controller", args, cli_args)
        rate = self.config.shared["control_rate_hz"]
        self.n = int(round(self.param("duration") * rate))
        self.msgs = TickCdr(T.period_ns(rate))
        self.make = lambda spec, model, s: spec.make_body_law(model, s, 1.0 / rate)  # noqa: E731
        self.swap = LawSwap(self, BODY_SECTION, self.make)
        prefix = self.get_namespace().rstrip("/")
        qos = T.tick_qos()
        self.pubs = [self.graph_publisher(JointState, prefix + T.corner_topic(c, T.REQUESTED_FORCE), qos,
                                          lifecycle=True) for c in T.CORNERS]
        read_odom, read_accel = self.msgs.reader("odometry"), self.msgs.reader("accel")
        self.create_subscription(Odometry, "/body/odom", lambda data: self.on_input(0, *read_odom(data)), qos, raw=True)
        self.create_subscription(AccelStamped, "/body/accel", lambda data: self.on_input(1, *read_accel(data)), qos,
                                 raw=True)
        self.start_inputs(("/body/odom", "/body/accel"))

    def process(self):
        for k, odom, accel in self.inputs.complete():
            self.law = self.swap.take(self.law)
            body = T.body_measurement(self.received_values(0, k, odom), self.received_values(1, k, np.array(accel)))
            force, rate = self.law.step(body)
            for i, pub in enumerate(self.pubs):
                self.send(*pub, self.msgs.requested_force(force[0, i], rate[0, i], k))
            if k >= self.n:
                self.finish()


def main(args=None):
    return main_for(BodyController, args)


if __name__ == "__main__":
    sys.exit(main())
