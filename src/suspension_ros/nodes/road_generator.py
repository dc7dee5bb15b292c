"""ROS 2 node `road_generator`: the road of the run, one sample per control tick on /road.

Message in -> core -> message out: the whole road of the run is made once (`scenario_road`, as the
batch simulator makes it: from the seed, or with `road_from` read from a bag),
and sample k is published stamped t_k. Pacing follows
the plant's /clock: when /clock says t_k, samples up to k + 1 + lookahead are out (the plant needs
k + 1 to step), so the road never runs far ahead of the graph and never makes the plant wait.
"""

import sys

from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from suspension_bag import BagError
from suspension_config.scenario import scenario_road
from suspension_params import INT, STR, Param
from suspension_ros import topics as T
from suspension_ros.node_base import GraphNode, main_for
from suspension_ros.tick_cdr import TickCdr


class RoadGenerator(GraphNode):
    SECTION = "road_generator"
    USES_REST = False  # it makes the road only
    LOCAL = (
        Param("lookahead", INT, 2, "", "road samples published ahead of the tick the plant needs", min=0, max=100),
        Param("road_from", STR, "", "", "bag whose recorded /road samples are published instead of a generated "
              "road (empty: generate from road_generator.*)"),
    )

    def __init__(self, args=None, cli_args=None):
        super().__init__("road_generator", args, cli_args)
        cfg = self.config
        self.dt_ns = T.period_ns(cfg.shared["control_rate_hz"])
        try:
            self.road = scenario_road(cfg, self.param("duration"), self.param("road_from"))
        except BagError as exc:  # it names the file and what is wrong
            raise SystemExit(f"{self.get_fully_qualified_name()}: {exc}") from None
        self.n = self.road.shape[0] - 1
        self.msgs = TickCdr(self.dt_ns)
        self.pub = self.graph_publisher(JointState, T.ROAD, T.tick_qos())
        read_clock = self.msgs.reader("clock")
        self.create_subscription(Clock, T.CLOCK, lambda data: self.on_clock(read_clock(data)), T.clock_qos(), raw=True)
        self.next = 0        # next sample to publish
        self.allowed = -1    # highest sample the clock allows
        self.open_when_discovered(lambda: self.publish_up_to(1 + self.param("lookahead")), 0.01)

    def on_clock(self, k):
        self.publish_up_to(k + 1 + self.param("lookahead"))

    def publish_up_to(self, k):
        self.allowed = max(self.allowed, min(k, self.n))
        if not self.ready:
            return
        while self.next <= self.allowed:
            self.send(*self.pub, self.msgs.road(self.road[self.next], self.next))
            self.next += 1
        if self.next > self.n:
            self.finish()

    def status(self):
        return 0, "finished" if self.finished else "running", {"samples": self.n + 1, "next": self.next}


def main(args=None):
    return main_for(RoadGenerator, args)


if __name__ == "__main__":
    sys.exit(main())
