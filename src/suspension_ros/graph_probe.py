"""What the launcher sees of its ROS domain, and the evidence it gives the graph: the nodes in the
graph, who publishes and subscribes which topic, the recorder's progress and the controller
nodes' lifecycle transitions, through one hidden node of its own (`/_suspension_sil_launcher`: no
services, hidden from `ros2 node list`), which publishes /lost_nodes: every node the launcher
knows to be lost (its process exited, it left the graph, its lifecycle left the active state).

The decisions are plain functions of what the probe saw, so they are tested without ROS:
`foreign_publishers` (another graph, or a stray publisher, in the domain before a run starts),
`double_publishers` (two nodes on a topic the plant or a strut applies), `missing_endpoints` (what
an external node has not yet subscribed or published).
"""


from . import topics as T

PROBE_NAME = "_suspension_sil_launcher"


def fqn(namespace, name):
    return f"{namespace.rstrip('/')}/{name}"


def applied_topics(table):
    """The topics whose every message is applied by its receiver: valve commands (the plant) and
    requested forces (a strut controller). One publisher each, never two."""
    return [t.name for t in table if t.name.endswith("/" + T.VALVE_COMMAND) or t.name.endswith("/" + T.REQUESTED_FORCE)]


def foreign_publishers(table, publishers_of, nodes, allowed=()):
    """Lines naming what in the domain belongs to another graph: a node called /plant, a /clock
    publisher, or a publisher on a topic of `table` that is not one of `allowed` (the external
    nodes; none of the run's own nodes is up yet). `publishers_of(topic)`: node names; `nodes`:
    the node names in the domain. Subscribers (recorders, Foxglove, `ros2 topic echo`) are welcome."""
    found = []
    if "/plant" in nodes:
        found.append("a node /plant")
    for topic in dict.fromkeys([T.CLOCK] + [t.name for t in table]):
        stray = [n for n in publishers_of(topic) if n not in allowed]
        if stray:
            found.append(f"{topic} published by {', '.join(sorted(set(stray)))}")
    return found


def double_publishers(topic_names, publishers_of):
    """{topic: [node names]} of the topics with more than one publisher."""
    both = {}
    for topic in topic_names:
        names = publishers_of(topic)
        if len(names) > 1:
            both[topic] = sorted(names)
    return both


def missing_endpoints(table, node, published, subscribed):
    """["publish /x", "subscribe /y", ...] that the graph's contract asks of `node` and that its
    endpoints (`published`, `subscribed`: topic names) do not have yet."""
    missing = [f"publish {t.name} ({t.type})" for t in table if t.publisher == node and t.name not in published]
    missing += [f"subscribe {t.name} ({t.type})" for t in table if node in t.subscribers and t.name not in subscribed]
    return missing


def contract_lines(table, node):
    """What the launcher prints it waits for: the topics `node` must subscribe and publish."""
    return ([f"  subscribe {t.name} ({t.type})" for t in table if node in t.subscribers]
            + [f"  publish   {t.name} ({t.type}, one message stamped t_k per tick k)" for t in table
               if t.publisher == node])


class GraphProbe:
    """A hidden node in `domain_id`, for the launcher: graph queries and the recorder's ack (the
    sim time reached). Spin it with `spin_once`; `close()` when done."""

    def __init__(self, domain_id):
        from .launch import own_participant_discovery
        own_participant_discovery()
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import Header
        self.context = Context()
        rclpy.init(args=["--ros-args", "--disable-external-lib-logs", "--disable-rosout-logs"],
                   context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(PROBE_NAME, context=self.context, enable_rosout=False,
                                      start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.acked_ns = None  # the stamp of the recorder's latest ack: every topic recorded up to it
        self.lost = []  # (node, event, reason), oldest first: what /lost_nodes holds
        self._lost_pub = self.node.create_publisher(DiagnosticArray, T.LOST_NODES, T.lost_qos())
        # best effort, depth 1: the recorder never waits for the launcher
        self.node.create_subscription(Header, T.RECORDER_ACK, self._on_ack, QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))

    def watch_lifecycle(self, nodes):
        """Say a node of `nodes` lost when its lifecycle leaves the active state (deactivate,
        shutdown, error): an inactive node publishes nothing, and lockstep must not wait for it."""
        from lifecycle_msgs.msg import State, TransitionEvent
        leaving = {State.TRANSITION_STATE_DEACTIVATING, State.TRANSITION_STATE_SHUTTINGDOWN,
                   State.TRANSITION_STATE_ERRORPROCESSING}

        def on_event(node):
            def callback(msg):
                if msg.start_state.id == State.PRIMARY_STATE_ACTIVE and msg.goal_state.id in leaving:
                    self.lose(node, "inactive", f"lifecycle: {msg.goal_state.label} (no longer active)")
            return callback

        for node in nodes:
            self.node.create_subscription(TransitionEvent, f"{node}/transition_event", on_event(node), 10)

    def lose(self, node, event, reason):
        """Publish that `node` is lost (`event` one of topics.LOST_EVENTS), with every earlier loss."""
        self.lost.append((node, event, reason))
        self._lost_pub.publish(T.lost_nodes(self.lost))

    def _on_ack(self, msg):
        self.acked_ns = msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec

    def spin_once(self, timeout_s):
        self.executor.spin_once(timeout_sec=timeout_s)

    def nodes(self):
        return {fqn(ns, name) for name, ns in self.node.get_node_names_and_namespaces()} - {"/" + PROBE_NAME}

    def publishers_of(self, topic):
        return [fqn(i.node_namespace, i.node_name) for i in self.node.get_publishers_info_by_topic(topic)]

    def endpoints(self, node):
        """(published, subscribed) topic names of `node` (empty while it is not in the graph)."""
        from rclpy._rclpy_pybind11 import NodeNameNonExistentError
        ns, name = node.rsplit("/", 1)
        try:
            return ({t for t, _ in self.node.get_publisher_names_and_types_by_node(name, ns or "/")},
                    {t for t, _ in self.node.get_subscriber_names_and_types_by_node(name, ns or "/")})
        except NodeNameNonExistentError:
            return set(), set()

    def close(self):
        self.executor.shutdown(timeout_sec=0.5)
        self.node.destroy_node()
        self.context.try_shutdown()
