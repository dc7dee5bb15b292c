"""What every node of the graph shares: parameters declared from their `Param`s (descriptions,
ranges, read-only), the configuration loaded from ``--params-file`` with our YAML loader, run-time
validation, diagnostics with publication counts, in-process delivery, the discovery gate, and
`main`.

Parameters. A node declares the shared (``/**``) parameters and those of its own section with
the values of ``load_config(preset, <every --params-file given>)``, so ``--ros-args --params-file
config/paper.yaml`` and ``-p key:=value`` both work, for namespaced nodes too (the file's
``strut_controller`` section applies to ``/fr/strut_controller``). Every value is then checked
again by the configuration loader (ranges, choices, cross checks; the static equilibrium too in
a node that uses the car's rest state, `USES_REST`) and a bad one stops the node with the
loader's message. Then the node-local parameters: `PRESET` and `EVERY_NODE`, which
every node has, and the node's own (`extra_parameters`), each checked by `Param.normalise`. A
parameter set at run time goes through the same check and is refused with its reason; most are
read-only (the plant packs the configuration once, the road is seeded once).
"""

import gc
import math
import os
import signal
import sys
import time
import warnings

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.lifecycle import LifecycleNode
from rclpy.node import Node
from rclpy.parameter import Parameter

from suspension_config import schema
from suspension_config.loader import ConfigError, ConfigWarning, load_config
from suspension_controller import registry
from suspension_params import FLOAT, FLOAT4, INT, INT64_MAX, INT64_MIN, ROS_TYPE, STR, STR_LIST, Param

from . import intraprocess
from .launch import stacks_on_signal
from .topics import (
    DIAGNOSTICS,
    LOST_NODES,
    absolute,
    diagnostic_array,
    lost_events,
    lost_qos,
    node_keys,
    status_qos,
    subscribers_of,
)

#: read first: the configuration is loaded with it
PRESET = Param("preset", STR, "paper", "", "base preset (paper, realistic or a YAML path) under the --params-file "
               "overlays")
#: what every node of the graph needs (one that does not, ignores it)
EVERY_NODE = (
    Param("duration", FLOAT, 10.0, "s", "simulated time of the run", min=1e-6),
    Param("graph", STR_LIST, tuple(node_keys()), "", "fully qualified names of the graph's nodes (who must "
          "subscribe before a node publishes)"),
)


def params_files(args):
    """The paths given with --params-file inside --ros-args sections of `args`."""
    files, in_ros = [], False
    it = iter(args or [])
    for a in it:
        if a == "--ros-args":
            in_ros = True
        elif a == "--":
            in_ros = False
        elif in_ros and a == "--params-file":
            files.append(next(it, None))
        elif in_ros and a.startswith("--params-file="):
            files.append(a.split("=", 1)[1])
    return [f for f in files if f]


def _descriptor(p):
    """The ROS 2 descriptor of `p`. A ROS range is inclusive: a strict bound is said in
    additional_constraints (`Param.range_text`) and enforced by `Param.normalise`."""
    d = ParameterDescriptor(description=f"{p.description} [{p.unit or '-'}]",
                            type=getattr(ParameterType, ROS_TYPE[p.type]), read_only=p.read_only,
                            additional_constraints=p.range_text())
    if p.min is None and p.max is None:
        return d
    if p.type == INT:
        d.integer_range = [IntegerRange(from_value=INT64_MIN if p.min is None else int(p.min),
                                        to_value=INT64_MAX if p.max is None else int(p.max), step=0)]
    elif p.type == FLOAT:
        d.floating_point_range = [FloatingPointRange(from_value=-math.inf if p.min is None else float(p.min),
                                                     to_value=math.inf if p.max is None else float(p.max),
                                                     step=0.0)]
    return d


class Stagger:
    """Phases for the periodic housekeeping of one process's nodes (statuses, graph scans, the
    bag's flushes): the calls of the n-th timer made here fall at epoch + n * spacing modulo its
    period, the epoch being the first one's creation. In the composed process the eight nodes'
    1 s statuses, made at the same instant, otherwise fell due together, about 1.5 ms of work in
    one tick of the 1 kHz real-time graph."""

    def __init__(self, spacing):
        self.spacing = spacing
        self.epoch = None
        self.count = 0

    def delay(self, period, now):
        """Steady-clock wait [s] from `now` to the start of the next timer (0 < delay <= period):
        from then, a call every period."""
        if self.epoch is None:
            self.epoch = now
        phase = self.epoch + self.count * self.spacing
        self.count += 1
        return period - (now - phase) % period


#: 61 ms: the first 16 timers' calls stay 12 ms or more apart at the periods of 0.5 and 1 s
HOUSEKEEPING = Stagger(0.061)


class StaggeredTimer:
    """A steady-clock timer of `period` started after `delay` [s] (`Stagger`): calls at
    creation + delay + k period, k >= 1."""

    def __init__(self, node, period, callback, delay):
        self._node = node
        self.timer = node.create_timer(period, callback, clock=node.steady, autostart=False)
        self._starter = node.create_timer(delay, self._start, clock=node.steady)

    def _start(self):
        self._node.destroy_timer(self._starter)
        self._starter = None
        self.timer.reset()

    def cancel(self):
        """No more calls (before or after the first one); the timers stay the node's."""
        if self._starter is not None:
            self._starter.cancel()
        self.timer.cancel()

    def destroy(self):
        """No more calls, and the timers destroyed."""
        if self._starter is not None:
            self._node.destroy_timer(self._starter)
            self._starter = None
        self._node.destroy_timer(self.timer)


class GraphBehaviour:
    """A Node of the graph. Subclasses give `SECTION` (their config section or None) and
    `LOCAL` (their node-local parameters, tuple of `Param`), and call
    `super().__init__(name, args, cli_args)`."""

    SECTION = None
    LOCAL = ()
    #: the node uses the car's rest state (solves or simulates it): its configuration is refused
    #: without a static equilibrium, as the launching command refuses it; a node that does not
    #: (False) leaves that solve out of its start (`load_config`'s rest_check)
    USES_REST = True
    #: the node's work is done and its process may end (`main_for` spins until then)
    done = False

    def __init__(self, name, args=None, cli_args=None):
        super().__init__(name, cli_args=cli_args)
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.exit_code = 0
        self.finished = False
        self.ready = False  # the discovery gate is open (`open_when_discovered`)
        self.published = {}
        self._fatal = None
        self.gated = []  # (publisher, its topic, the graph's subscribers of it): the discovery gate
        self._param_specs = {}
        self._cache = {}
        self.config = self._load_parameters(args if args is not None else sys.argv)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, status_qos())
        self.graph = self.param("graph")
        self._diag_wanted = 1 if "/metrics" in self.graph else 0
        self._diag_timer = self.housekeeping_timer(1.0, self.publish_diagnostics)
        self.add_on_set_parameters_callback(self._on_set)
        self.add_post_set_parameters_callback(self._after_set)

    # ---------------------------------------------------------------- parameters
    def _load_parameters(self, args):
        try:
            registry.load_plugins()  # the controllers, and so the schema, the command offered
        except registry.PluginError as exc:
            raise SystemExit(f"{self.get_fully_qualified_name()}: {exc}") from None
        self._declare(PRESET, PRESET.default)
        preset = self.get_parameter("preset").value
        files = params_files(args)
        try:
            with warnings.catch_warnings():  # the launcher shows them once, not every node
                warnings.simplefilter("ignore", ConfigWarning)
                config = load_config(preset, files, rest_check=self.USES_REST)
        except ConfigError as exc:
            raise SystemExit(f"{self.get_fully_qualified_name()}: configuration error: {exc}") from None
        sections = [schema.SHARED] + ([self.SECTION] if self.SECTION in schema.node_sections() else [])
        declared = {section: self.section_values(section, config.section(section)) for section in sections}
        for section, values in declared.items():
            for key, p in schema.params(section).items():
                if key in values:  # not an optional key the files do not set (model.* overrides)
                    self._declare(p, values[key])
        for p in EVERY_NODE + tuple(self.extra_parameters(config)):
            self._declare(p, p.default)
        # every value through the loader again: ranges, choices and cross checks of the schema
        sets = []
        for name, p in self._param_specs.items():
            value = self.get_parameter(name).value
            if not p.section:
                try:
                    p.normalise(value)
                except ValueError as exc:
                    raise SystemExit(f"{self.get_fully_qualified_name()}: parameter {name}: {exc}") from None
            elif value != declared[p.section][name]:
                sets.append(f"{schema.qualified(p.section, name)}={_yaml(value)}")
        if sets:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", ConfigWarning)
                    config = load_config(preset, files, sets, rest_check=self.USES_REST)
            except ConfigError as exc:
                raise SystemExit(f"{self.get_fully_qualified_name()}: configuration error: {exc}") from None
        self.config_layers = (preset, files, sets)  # what `load_config` made `config` of
        return config

    def section_values(self, section, values):
        """The values {key: value} of a configuration section this node declares as parameters;
        default: the section as loaded."""
        return values

    def extra_parameters(self, config):
        """The node's own node-local parameters (`Param`s); default: the class's LOCAL."""
        return self.LOCAL

    def _declare(self, p, value):
        # ROS reads `1` as an integer where a double is declared: accept it as the loader does
        overrides = getattr(self, "_parameter_overrides", {})
        over = overrides.get(p.key)
        if over is not None and p.type == FLOAT and type(over.value) is int:
            overrides[p.key] = Parameter(p.key, Parameter.Type.DOUBLE, float(over.value))
        elif over is not None and p.type == FLOAT4 and isinstance(over.value, (list, tuple)) and all(
                type(e) is int for e in over.value):
            overrides[p.key] = Parameter(p.key, Parameter.Type.DOUBLE_ARRAY, [float(e) for e in over.value])
        try:
            self.declare_parameter(p.key, p.normalise(value), _descriptor(p))
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            raise SystemExit(f"{self.get_fully_qualified_name()}: parameter {p.key}: {exc}") from None
        self._param_specs[p.key] = p

    def param(self, name):
        """A parameter's value (cached: hot paths read it every tick; kept current by a
        post-set callback)."""
        try:
            return self._cache[name]
        except KeyError:
            value = self._cache[name] = self.get_parameter(name).value
            return value

    def _after_set(self, parameters):
        for p in parameters:
            self._cache[p.name] = p.value

    def _on_set(self, parameters):
        for p in parameters:
            spec = self._param_specs.get(p.name)
            if spec is None:
                continue
            try:
                if spec.read_only:
                    raise ValueError("read-only for a run")
                spec.normalise(p.value)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=f"{p.name}: {exc}")
        reason = self.check_parameter_change({p.name: p.value for p in parameters})
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def check_parameter_change(self, changes):
        """Reason to refuse a set of valid values taken together (None: accept)."""
        return None

    # ---------------------------------------------------------------- publishing and status
    def count(self, topic, n=1):
        self.published[topic] = self.published.get(topic, 0) + n

    def send(self, publisher, topic, msg):
        """Publish and count. Counted first: in the composed process the message's reaction chain
        (down to the end of the run and its final counts) runs before publish returns."""
        self.count(topic)
        publisher.publish(msg)

    def status(self):
        """(level, message, {key: value}) of this node; subclasses add their own."""
        return 0, "finished" if self.finished else "running", {}

    def publish_diagnostics(self):
        if self._diag_pub.get_subscription_count() < self._diag_wanted:
            return  # the recorder has not discovered us yet: a status now would be lost, and counted
        level, message, values = self.status()
        if self._fatal:  # whatever a subclass's status says
            level, message = 2, self._fatal
        self.count(DIAGNOSTICS)  # this message included
        arr = diagnostic_array(self.get_fully_qualified_name(), message,
                               {"finished": self.finished, "published": self.published, **values}, level)
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)

    def finish(self):
        """Mark the node's work done: a last status with its final counts, no more periodic ones."""
        if self.finished:
            return
        self.finished = True
        self._diag_timer.cancel()
        self.publish_diagnostics()

    def housekeeping_timer(self, period, callback):
        """A steady-clock timer for periodic work beside the ticks, staggered against the
        process's other such timers (`HOUSEKEEPING`)."""
        return StaggeredTimer(self, period, callback, HOUSEKEEPING.delay(period, time.monotonic()))

    def fail(self, message):
        """A fatal error: log it, say it in /diagnostics, and stop the node (exit code 1)."""
        self.get_logger().error(message)
        self.exit_code = 1
        self._fatal = message
        try:
            self.publish_diagnostics()
        except Exception:  # noqa: BLE001 - the message above is what matters
            pass
        raise SystemExit(message)

    def close(self):
        """Release files and the like (the node is about to be destroyed)."""

    # ---------------------------------------------------------------- in-process delivery
    def create_publisher(self, msg_type, topic, qos_profile, **kwargs):
        return self._in_process(super().create_publisher(msg_type, topic, qos_profile, **kwargs), msg_type, topic)

    def create_lifecycle_publisher(self, msg_type, topic, qos_profile, **kwargs):
        # rclpy's calls Node.create_publisher directly, past the override above
        return self._in_process(super().create_lifecycle_publisher(msg_type, topic, qos_profile, **kwargs),
                                msg_type, topic)

    def _in_process(self, pub, msg_type, topic):
        name = self.resolve_topic_name(topic)
        bus = intraprocess.bus_for(name)
        return pub if bus is None else intraprocess.IntraPublisher(bus, pub, name, msg_type)

    def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
        name = self.resolve_topic_name(topic)
        bus = intraprocess.bus_for(name)
        if bus is None:
            return super().create_subscription(msg_type, topic, callback, qos_profile, **kwargs)
        return bus.subscribe(name, msg_type, callback, kwargs.get("raw", False))

    def destroy_publisher(self, publisher):
        return super().destroy_publisher(getattr(publisher, "_pub", publisher))

    def destroy_subscription(self, subscription):
        if isinstance(subscription, intraprocess.IntraSubscription):
            subscription.destroy()
            return True
        return super().destroy_subscription(subscription)

    # ---------------------------------------------------------------- evidence of lost nodes
    def watch_lost(self, callback):
        """Call `callback(node, event, reason)` once for each node lost (/lost_nodes, which the
        launcher publishes: a process exited, a node left the graph or its lifecycle left active).
        In lockstep this is the only way a node stops being waited for: slow is never lost."""
        seen = [0]

        def on_lost(msg):
            events = lost_events(msg)
            for node, event, reason in events[seen[0]:]:
                callback(node, event, reason)
            seen[0] = max(seen[0], len(events))

        self.create_subscription(DiagnosticArray, LOST_NODES, on_lost, lost_qos())

    # ---------------------------------------------------------------- discovery gate
    def graph_publisher(self, msg_type, topic, qos_profile, lifecycle=False):
        """(publisher, absolute topic name), the pair `send` takes, of a topic of the graph (a
        relative name is in the node's namespace); the discovery gate waits until it has as many
        subscribers as the graph has for it."""
        name = topic if topic.startswith("/") else absolute(self.get_namespace(), topic)
        make = self.create_lifecycle_publisher if lifecycle else self.create_publisher
        pub = make(msg_type, topic, qos_profile)
        self.gated.append((pub, name, subscribers_of(name, self.graph)))
        self.published.setdefault(name, 0)  # a topic of the graph that sends nothing says so: 0
        return pub, name

    def _matched(self, pub, topic, subscribers):
        """Whether `pub` has matched the graph's `subscribers` of `topic`: each is in the ROS graph
        with a subscription, and the publisher has matched every subscription the graph shows (an
        observer, e.g. `ros2 topic echo` or a test's probe, counts too but never opens the gate for
        a subscriber of the graph that is not there yet)."""
        if isinstance(pub, intraprocess.IntraPublisher):  # composed: the in-process subscriptions are there
            return pub.get_subscription_count() >= len(subscribers)
        readers = self.get_subscriptions_info_by_topic(topic)
        names = {f"{r.node_namespace.rstrip('/')}/{r.node_name}" for r in readers}
        return set(subscribers) <= names and pub.get_subscription_count() >= len(readers)

    def open_when_discovered(self, callback, period):
        """Every `period` [s] until each graph publisher has its subscribers; then `ready` is true
        and `callback()` runs, once (a message sent before would be lost)."""
        def poll():
            if all(self._matched(*gate) for gate in self.gated):
                self.ready = True
                timer.cancel()
                callback()
        timer = self.create_timer(period, poll, clock=self.steady)


def _yaml(value):
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(repr(float(v)) for v in value) + "]"
    return repr(value)


class GraphNode(GraphBehaviour, Node):
    """A plain node of the graph (road generator, plant, recorder)."""


class LifecycleGraphNode(GraphBehaviour, LifecycleNode):
    """A managed node of the graph (the controllers)."""


def ignore_keyboard_interrupt():
    """Before rclpy.init: let SIGINT stop the process through rclpy's own handler only (it shuts
    the context down and `spin` returns), not also as a KeyboardInterrupt, which Python raises
    wherever the main thread is, e.g. half-way through a callback writing the bag."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def spin(nodes, until):
    """Spin nodes on one EventsExecutor until `until()` is true (checked after every callback and
    at least every 50 ms) or shutdown; in-process deliveries run between two callbacks. Returns
    normally on Ctrl-C / SIGTERM (rclpy's ExternalShutdownException)."""
    executor = EventsExecutor()
    for n in nodes:
        executor.add_node(n)
    # The start leaves ~160 000 long-lived objects (numpy, scipy, rclpy, numba): Python's full
    # collections went through all of them, 80 to 230 ms each, early in a run (seen in every
    # node, and in the composed process a hundred late ticks of the 1 kHz real-time graph).
    # Frozen, they are never scanned again; what the run allocates is still collected.
    gc.freeze()
    try:
        while rclpy.ok() and not until():
            executor.spin_once(timeout_sec=0.0 if intraprocess.pending() else 0.05)
            intraprocess.drain()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # SIGINT / SIGTERM shut the context down from rclpy's signal thread while a callback may be
        # running: its next publish fails ("context is invalid") and the executor passes that on
        if rclpy.ok():
            raise
    finally:
        executor.shutdown(timeout_sec=0.5)


def end_process(code):
    """End this node process with `code`, its node destroyed and the context shut down: flush
    stdout and stderr, then `os._exit`, past the interpreter's finalization. That finalization is
    a last garbage collection of the ~160 000 objects numpy, scipy and rclpy leave, about 0.5 s of
    CPU per node; a graph stops all its nodes at once, and on a loaded 2-core machine 13 of them
    needed 15 s for it, past the launcher's SIGINT grace, with rclpy's signal handler still in
    place to swallow the SIGTERM that follows. Nothing is left for it to do: the node's files
    (the bag) are closed and its DDS participant went with the node."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


#: set by the launcher for the processes it starts: wait for its go (`held_start`)
HELD_START = "SUSPENSION_SIL_HELD_START"


def held_start(classes):
    """In a process the launcher started (HELD_START set): import what the start of nodes of
    `classes` needs beyond their modules (scipy.optimize, for the equilibrium of a node that uses
    the rest state), then wait for the launcher's ``go`` line on stdin, before any ROS
    participant exists: the launcher checks the domain meanwhile (3 s), and a node's imports are
    about half of its CPU to start. Anything but ``go`` (the launcher gave up) ends the process."""
    if os.environ.get(HELD_START) != "1":
        return
    if any(c.USES_REST for c in classes):
        import scipy.optimize  # noqa: F401
    try:
        line = sys.stdin.readline()
    except KeyboardInterrupt:
        line = ""
    if line.strip() != "go":
        end_process(0)


def main_for(cls, args=None):
    """`main(args=None)` of a node: init, build the node, spin, close, end the process with the
    node's exit code (`end_process`: it does not return)."""
    argv = list(sys.argv if args is None else args)
    held_start([cls])
    ignore_keyboard_interrupt()
    stacks_on_signal()
    rclpy.init(args=argv)
    node = None
    code = 0
    try:
        node = cls(args=argv)
        spin([node], until=lambda: node.done)
        code = node.exit_code
    except SystemExit as exc:
        if isinstance(exc.code, str):
            print(exc, file=sys.stderr)
        code = 1 if exc.code not in (0, None) else 0
    except KeyboardInterrupt:
        code = 0
    finally:
        if node is not None:
            try:
                node.close()
            finally:
                node.destroy_node()
        rclpy.try_shutdown()
    end_process(code)
