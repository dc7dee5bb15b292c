"""`suspension-sil swap`: switch a running graph to another controller set at one tick boundary.

The set must be up as a hot standby (`run --standby NAME`, or joined while the graph runs:
`standby start NAME`, or your own nodes under /NAME). Its nodes are started through their
lifecycle first if they are not active (configure, activate); the plant is then asked to select
it (parameter `controller_set` of /plant, refused with its reason, e.g. while the set has not
sent a command for every corner yet), and the swap event it publishes on /controller_swap is
printed. `--retire` deactivates the previous set's nodes afterwards: the set that event names as
`from`, the one the plant applied before (a scheduled swap may have changed it since the run
started).
"""

import json
import sys
import time

from suspension_config.scenario import number, option
from suspension_ros.launch import domain_id, environment_domain_id, own_participant_discovery

from ..cli import BAD_INPUT, FAILED, OK


def add_parser(sub):
    p = sub.add_parser("swap", help="swap a running graph to another controller set (hot standby)")
    p.add_argument("--to", required=True, metavar="SET", help="controller set to select (e.g. adaptive)")
    p.add_argument("--domain-id", type=option(domain_id), default=None, metavar="D",
                   help="ROS_DOMAIN_ID of the graph, 0..232 (default: $ROS_DOMAIN_ID, else 0)")
    p.add_argument("--retire", action="store_true", help="deactivate the previous set's nodes after the swap")
    p.add_argument("--timeout", type=number(min=0.0, min_exclusive=True), default=20.0, metavar="S",
                   help="give up after S s of wall time (default %(default)g)")
    p.add_argument("--json", action="store_true", help="print the swap event as JSON")
    p.set_defaults(func=main)


class SwapClient:
    """An rclpy node of its own context in the graph's domain: lifecycle and parameter calls."""

    def __init__(self, domain):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("swap_client", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.events = []

    def wait(self, future, timeout, what):
        end = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > end:
                raise TimeoutError(f"no answer from {what} within {timeout:g} s")
            self.executor.spin_once(timeout_sec=0.02)
        return future.result()

    def call(self, srv_type, name, request, timeout):
        client = self.node.create_client(srv_type, name)
        end = time.monotonic() + timeout
        while not client.wait_for_service(timeout_sec=0.1):
            self.executor.spin_once(timeout_sec=0.0)
            if time.monotonic() > end:
                raise TimeoutError(f"service {name} not found (is the graph running in this domain?)")
        return self.wait(client.call_async(request), max(0.1, end - time.monotonic()), name)

    def parameter(self, node, name, timeout):
        from rcl_interfaces.srv import GetParameters
        answer = self.call(GetParameters, f"{node}/get_parameters", GetParameters.Request(names=[name]), timeout)
        from rclpy.parameter import parameter_value_to_python
        return parameter_value_to_python(answer.values[0])

    def set_parameter(self, node, name, value, timeout):
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return self.call(SetParameters, f"{node}/set_parameters", request, timeout).results[0]

    def nodes(self, settle=0.5):
        """The fully qualified names of the nodes in the graph, after `settle` [s] of discovery."""
        end = time.monotonic() + settle
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
        return [f"{ns.rstrip('/')}/{name}" for name, ns in self.node.get_node_names_and_namespaces()]

    def lifecycle(self, node, timeout):
        from lifecycle_msgs.srv import GetState
        return self.call(GetState, f"{node}/get_state", GetState.Request(), timeout).current_state.label

    def transition(self, node, transition_id, timeout):
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState
        request = ChangeState.Request(transition=Transition(id=transition_id))
        if not self.call(ChangeState, f"{node}/change_state", request, timeout).success:
            raise RuntimeError(f"{node}: lifecycle transition {transition_id} refused")

    def follow_swaps(self, timeout):
        """Subscribe to /controller_swap and wait until the plant's publisher is matched (the topic
        is volatile: an event sent before that would be lost)."""
        from diagnostic_msgs.msg import DiagnosticArray

        from suspension_ros import topics as T
        sub = self.node.create_subscription(DiagnosticArray, T.CONTROLLER_SWAP, lambda m: self.events.extend(
            T.diagnostic_status(st)[2] for st in m.status), T.status_qos())
        end = time.monotonic() + timeout
        while sub.get_publisher_count() < 1:
            if time.monotonic() > end:
                raise TimeoutError(f"the plant's {T.CONTROLLER_SWAP} publisher not found within {timeout:g} s")
            self.executor.spin_once(timeout_sec=0.02)

    def close(self):
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def set_nodes(graph, prefix):
    """The nodes of the controller set under `prefix` ("" or "/<set>") in a graph's node list."""
    from suspension_ros.topics import set_node_names
    return [n for n in set_node_names(prefix, True) if n in graph]


def swap(client, target, retire, timeout):
    """Select `target` on the running graph; returns the swap event. Raises RuntimeError with the
    plant's reason, TimeoutError when something does not answer."""
    from lifecycle_msgs.msg import Transition

    from suspension_ros import topics as T
    from suspension_ros.topics import set_node_names
    end = time.monotonic() + timeout
    left = lambda: max(0.1, end - time.monotonic())  # noqa: E731
    launched = list(client.parameter("/plant", "graph", left()))
    root = client.parameter("/plant", "controller", left())

    def find(name):
        """(graph, the prefix of set `name`) once the graph shows the set's four strut controllers
        (with the sets that joined while the graph runs: one may be starting now)."""
        while True:
            graph = launched + sorted(client.nodes())
            sets = {(prefix.strip("/") or root): prefix for prefix, _ in T.controller_sets(graph)}
            if name in sets and all(n in graph for n in set_node_names(sets[name], False)):  # the struts
                return graph, sets[name]
            if time.monotonic() > end:
                raise RuntimeError(f"no controller set {name!r} in the graph; sets: {', '.join(sets)}")

    graph, prefix = find(target)
    for node in set_nodes(graph, prefix):  # lifecycle: load and start the set if it is not running
        state = client.lifecycle(node, left())
        if state == "unconfigured":
            client.transition(node, Transition.TRANSITION_CONFIGURE, left())
            state = "inactive"
        if state == "inactive":
            client.transition(node, Transition.TRANSITION_ACTIVATE, left())
    client.follow_swaps(left())
    # refused for now: a set just activated, until it has sent a command for every corner; any set
    # while another swap waits for its tick
    passing = ("has not sent", " lags ", " is pending ")
    while True:
        result = client.set_parameter("/plant", "controller_set", target, left())
        if result.successful:
            break
        if not any(word in result.reason for word in passing) or time.monotonic() > end:
            raise RuntimeError(f"/plant refused the swap: {result.reason}")
        client.executor.spin_once(timeout_sec=0.05)
    while not (mine := [e for e in client.events if e["to"] == target]):
        if time.monotonic() > end:
            raise TimeoutError("the plant accepted the swap but published no swap event (has the run ended?)")
        client.executor.spin_once(timeout_sec=0.02)
    event = mine[0]
    if retire:  # the graph as it is now: the set left may have joined after the swap began
        graph, prefix = find(event["from"])
        for node in reversed(set_nodes(graph, prefix)):  # struts first: none waits for a silent body
            client.transition(node, Transition.TRANSITION_DEACTIVATE, left())
    return event


def graph_domain(domain_id, command):
    """The ROS domain of the running graph a command talks to: `--domain-id`, else
    $ROS_DOMAIN_ID, else 0; discovery on localhost unless ROS_AUTOMATIC_DISCOVERY_RANGE says
    otherwise. None, after printing the problem as `suspension-sil COMMAND: ...`, when
    $ROS_DOMAIN_ID is not a domain id (the caller exits with BAD_INPUT)."""
    import warnings
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    try:
        domain = domain_id if domain_id is not None else environment_domain_id() or 0
    except ValueError as exc:
        print(f"suspension-sil {command}: {exc}", file=sys.stderr)
        return None
    own_participant_discovery()
    return domain


def main(args):
    domain = graph_domain(args.domain_id, "swap")
    if domain is None:
        return BAD_INPUT
    client = SwapClient(domain)
    try:
        event = swap(client, args.to, args.retire, args.timeout)
    except (RuntimeError, TimeoutError) as exc:
        print(f"suspension-sil swap: {exc}", file=sys.stderr)
        return FAILED
    finally:
        client.close()
    if args.json:
        print(json.dumps(event))
    else:
        print(f"swapped {event['from']} -> {event['to']} at t = {event['t']:.4f} s (tick {event['tick']}, "
              f"command gap {1e3 * event['gap_s']:.1f} ms)")
    return OK
