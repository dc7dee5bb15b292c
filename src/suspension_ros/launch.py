"""The launcher of the graph: every node as its own process (or all in one with `composed`),
discovery on localhost in a domain of its own, a clean stop whatever happens.

    plan = graph_plan(...)        # which nodes, with which --ros-args
    result = launch(plan, ...)    # start, watch, stop; returns when the recorder closed the bag

No process is left behind: on success, on Ctrl-C / SIGTERM and when a node dies, every child
gets SIGINT (rclpy's clean shutdown), then SIGTERM, then SIGKILL; each child also has a parent
death signal, so even a SIGKILLed launcher takes its nodes with it. A dead plant, road generator
or recorder (which also steps the passive reference) fails the run with a message naming it (and the tail of its log);
a dead controller node is a fault the plant handles (held, then passive valve).

The launcher is the graph's evidence of lost nodes: in lockstep no node decides by the wall clock
that another is gone; the launcher publishes on /lost_nodes each controller node whose process
exited, each external node that left the graph (a Fast DDS participant's lease: see
`fastdds_profile`) and each controller whose lifecycle left the active state, and the plant, the
strut controllers and the recorder stop waiting for it then, and only then.

External nodes (`graph_plan(external=...)`): controller nodes of the graph that the launcher does
not start. Before any node joins the domain it refuses one where another graph or a stray publisher
is (`graph_probe.foreign_publishers`), prints what each external node must subscribe and publish,
and waits until every one has those endpoints; the rest then start and run exactly as with the
built-in nodes (the plant and recorder do not know the difference). An external node that leaves
is a fault like a killed built-in one; a second publisher on a valve command or requested force
fails the run, naming both.

Run as ``python -m suspension_ros.launch PLAN.json``, this module is the composed process: the
same node classes, each with its own --ros-args, on one EventsExecutor.
"""

import ctypes
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field

from suspension_controller import registry

from . import topics as T

#: node kind -> (module, node class)
NODES = {"road_generator": ("suspension_ros.nodes.road_generator", "RoadGenerator"),
         "plant": ("suspension_ros.nodes.plant", "PlantNode"),
         "body_controller": ("suspension_ros.nodes.body_controller", "BodyController"),
         "strut_controller": ("suspension_ros.nodes.strut_controller", "StrutController"),
         "metrics": ("suspension_ros.nodes.metrics", "Metrics")}
CRITICAL = ("/road_generator", "/plant", "/metrics")
LOG_ARGS = ["--disable-external-lib-logs", "--disable-rosout-logs"]


class LaunchError(RuntimeError):
    """The run failed; the message names the node."""


@dataclass
class NodeSpec:
    fqn: str
    module: str
    node_class: str
    ros_args: list = field(default_factory=list)
    external: bool = False  # a node of the graph that someone else starts


def _quote(text):
    return "'" + str(text).replace("'", "''") + "'"


def node_spec(name, ns, module_key, common, params=(), extra=()):
    """The NodeSpec of node `name` in namespace `ns`, of kind `module_key` (NODES): its --ros-args
    are `common`, then `params` ("k:=v" each), then what `extra` [(fqn, [args])] adds for it."""
    fqn = f"{ns.rstrip('/')}/{name}"
    args = ["--ros-args", "-r", f"__node:={name}", "-r", f"__ns:={ns}"] + list(common)
    for p in params:
        args += ["-p", p]
    for who, more in extra:
        if who == fqn:
            args += list(more)
    return NodeSpec(fqn, *NODES[module_key], args)


def set_specs(controller, ns, common, extra=()):
    """The nodes of one controller set of `controller` under namespace `ns` ("/" for the set under
    test, "/<set>" for another): its body controller if the law has a body level, four strut
    controllers."""
    specs = []
    for fqn in T.set_node_names(ns.rstrip("/"), registry.get(controller).body_law is not None):
        node_ns, _, name = fqn.rpartition("/")
        corner = T.set_of(fqn)[1]
        specs.append(node_spec(name, node_ns or "/", name, common,
                               [f"controller:={controller}"] + ([f"corner:={corner}"] if corner else []), extra))
    return specs


def common_args(params_file, duration, graph, faults=()):
    """The --ros-args every node of a graph gets: its preset (the run's parameter file, absolute,
    so a node started from elsewhere finds it), duration and graph (node names)."""
    graph_arg = "graph:=[" + ", ".join(_quote(g) for g in graph) + "]"
    common = ["-p", f"preset:={_quote(os.path.abspath(params_file))}", "-p", f"duration:={float(duration)!r}",
              "-p", graph_arg]
    if faults:
        common += ["-p", f"faults:={_quote(';'.join(faults))}"]
    return common


def graph_plan(controller, duration, params_file, bag_path, realtime=False, command_line="", extra=(),
               standby=(), swap_at=(), faults=(), external=()):
    """The nodes of a run and their --ros-args. `params_file`: the run's complete parameter set
    (`Config.to_ros_yaml`), every node's preset, so the nodes load exactly what the command
    validated (a user preset, a plugin controller's settings). `extra`: (fqn, ["-p", "k:=v", ...]) additions;
    `standby`: controller names of hot-standby sets (nodes under /<name>); `swap_at`: (t [s], set
    name) swaps the plant makes; `faults`: fault-injection specs (`fault_injection`) for every
    receiving node; `external`: names of controller nodes (e.g. /fr/strut_controller) or of whole
    sets ("set:NAME") that are marked external (not started by `launch`)."""
    has_body = lambda name: registry.get(name).body_law is not None  # noqa: E731
    standby = [s for s in dict.fromkeys(standby) if s != controller]
    sets = set(standby) | {controller}
    for _, name in swap_at:
        if name not in sets:
            raise ValueError(f"swap to {name!r}: no such controller set (sets: {', '.join(sorted(sets))}); "
                             "start it with --standby")
    graph = T.node_keys(has_body(controller), [(name, has_body(name)) for name in standby])
    common = common_args(params_file, duration, graph, faults)
    plan = []

    def add(name, ns, module_key, params=()):
        plan.append(node_spec(name, ns, module_key, common, params, extra))

    add("road_generator", "/", "road_generator")
    swaps = ";".join(f"{float(t)!r}:{name}" for t, name in swap_at)
    add("plant", "/", "plant", [f"controller:={controller}", f"realtime:={'true' if realtime else 'false'}"]
        + ([f"swap_at:={_quote(swaps)}"] if swaps else []))
    for name, ns in [(controller, "/")] + [(name, f"/{name}") for name in standby]:
        plan += set_specs(name, ns, common, extra)
    add("metrics", "/", "metrics", [f"out:={_quote(bag_path)}", f"controller:={controller}",
                                    f"mode:={'realtime' if realtime else 'lockstep'}",
                                    f"command_line:={_quote(command_line)}"])
    controllers = controller_nodes(plan)
    wanted = set()
    for name in external:
        if name.startswith("set:"):
            prefix = "" if name[4:] == controller else f"/{name[4:]}"
            if name[4:] not in sets:
                raise ValueError(f"--external-set {name[4:]}: no such controller set (sets: {', '.join(sorted(sets))})")
            wanted |= {f for f in controllers if T.set_of(f)[0] == prefix}
        elif name in controllers:
            wanted.add(name)
        else:
            raise ValueError(f"--external {name}: not a controller node of this graph; they are {', '.join(controllers)}")
    for spec in plan:
        spec.external = spec.fqn in wanted
    return plan


#: the largest ROS domain id: a participant's DDS ports are 7400 + 250 x domain + offsets (up to
#: 11 + 2 x participant index), which must stay below 65536
MAX_DOMAIN_ID = 232


#: domain ids 1..FREE_DOMAINS are those a run (or a test) takes for itself
FREE_DOMAINS = 101


def free_domain(start=None):
    """A domain id within 1..FREE_DOMAINS (ROS 2's safe range on Linux) where no DDS participant of this
    machine is: Fast DDS binds the unicast discovery port 7410 + 250 d + 2 i for participant i of
    domain d, so a domain whose ports all bind is free. Starts at a place from the PID, so that two
    launchers starting together most likely try different domains."""
    import socket
    start = os.getpid() if start is None else start
    for j in range(FREE_DOMAINS):
        d = 1 + (start + j) % FREE_DOMAINS
        free = True
        for i in range(120):
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
                try:
                    sock.bind(("", 7410 + 250 * d + 2 * i))
                except OSError:
                    free = False
                    break
        if free:
            return d
    raise LaunchError("no free ROS domain in 1..101 on this machine; give one with --domain-id")


def domain_id(text):
    """The ROS domain id written in `text`; ValueError unless it is an integer in 0..MAX_DOMAIN_ID."""
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or not 0 <= value <= MAX_DOMAIN_ID:
        raise ValueError(f"a ROS domain id is an integer in 0..{MAX_DOMAIN_ID} (the DDS ports 7400 + 250 x domain "
                         f"+ offsets must stay below 65536), got {str(text)[:40]!r}")
    return value


def environment_domain_id():
    """ROS_DOMAIN_ID of the environment as an int (None when unset or empty, as ROS 2 reads it);
    ValueError naming the variable if it is not a domain id."""
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return None
    try:
        return domain_id(text)
    except ValueError as exc:
        raise ValueError(f"environment variable ROS_DOMAIN_ID={text[:40]}: {exc}") from None


#: the Fast DDS profile of the graph's nodes with localhost discovery: every socket on 127.0.0.1
#: (see the file for why it comes with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT)
LOOPBACK_PROFILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fastdds_loopback.xml")


def _own_profile(env):
    """Whether the user gave Fast DDS a profile: FASTRTPS_DEFAULT_PROFILES_FILE, or the file
    DEFAULT_FASTRTPS_PROFILES.xml in the working directory, which Fast DDS loads unless
    SKIP_DEFAULT_XML_FILE=1."""
    return bool(env.get("FASTRTPS_DEFAULT_PROFILES_FILE")) or (
        env.get("SKIP_DEFAULT_XML_FILE") != "1" and os.path.exists("DEFAULT_FASTRTPS_PROFILES.xml"))


def localhost_discovery(env):
    """Localhost discovery in environment `env` (a dict, or os.environ) unless
    ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise. With localhost discovery, no static peers and no
    profile of the user's, LOOPBACK_PROFILE, which gives the same discovery with every socket bound
    to 127.0.0.1 (rmw_fastrtps's LOCALHOST mode binds 0.0.0.0 and each interface)."""
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" and not env.get("ROS_STATIC_PEERS") \
            and not _own_profile(env):
        env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="SYSTEM_DEFAULT", FASTRTPS_DEFAULT_PROFILES_FILE=LOOPBACK_PROFILE)


def own_participant_discovery():
    """`localhost_discovery` for the participants this process makes (the launcher's probe, swap,
    standby, replay), if it has made none yet. Fast DDS reads its profile once per process: a
    process that has imported rclpy may hold a participant made without LOOPBACK_PROFILE, and the
    SYSTEM_DEFAULT range without the profile would discover on every interface; it keeps rmw's
    LOCALHOST mode."""
    if "rclpy" in sys.modules:
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    else:
        localhost_discovery(os.environ)


def graph_env(domain_id):
    """The environment of the graph's nodes: domain `domain_id`, `localhost_discovery`."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    localhost_discovery(env)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def die_with_parent():
    # PR_SET_PDEATHSIG = 1: the kernel sends SIGTERM to the node if the launcher dies, however it dies
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)
    except OSError:
        pass


def _tail(path, lines=15):
    try:
        with open(path, errors="replace") as f:
            return "".join(f.readlines()[-lines:])
    except OSError:
        return ""


class _Stop(Exception):
    pass


#: wall time the launcher's probe is given to discover what already runs in its domain [s]: a
#: publisher that is there takes about 2 s to be seen on this 2-core machine under load
DISCOVERY_S = 3.0
#: wall time a publisher found mixing is given for discovery to bring its node's name [s] (the
#: graph's own nodes are nameless for a moment too, longer under load)
NAME_WAIT_S = 10.0
#: how often the launcher looks at the graph while the run goes on [s]
GRAPH_CHECK_S = 0.5


#: the Fast DDS profile an external node should run with: a 2 s participant lease, so that the
#: launcher sees a dead one leave the graph within about 2 s (the default lease is 20 s, and
#: lockstep waits for a node until it is known to be gone)
EXTERNAL_PROFILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fastdds_external.xml")


def _wait_for_external(probe, table, external, timeout, echo):
    """Print once what each external node must do, then wait until it has those endpoints."""
    from .graph_probe import contract_lines, missing_endpoints
    for node in external:
        (echo or print)(f"waiting for the external node {node} (up to {timeout:g} s; Ctrl-C stops):\n"
                        + "\n".join(contract_lines(table, node)))
    if external:
        (echo or print)(f"start external nodes with FASTRTPS_DEFAULT_PROFILES_FILE={EXTERNAL_PROFILE} so that one "
                        "that dies is known to be gone within about 2 s (lockstep waits for it until then)")
    end = time.monotonic() + timeout
    while True:
        missing = {n: missing_endpoints(table, n, *probe.endpoints(n)) for n in external}
        missing = {n: m for n, m in missing.items() if m}
        if not missing:
            return
        if time.monotonic() > end:
            raise LaunchError("external nodes not ready within the --external-timeout of "
                              f"{timeout:g} s: " + "; ".join(f"{n} does not {', '.join(m)}" for n, m in missing.items()))
        probe.spin_once(0.1)


class _Guard:
    """No silent mixing: before the start, no node /plant, no /clock publisher and no publisher on a
    topic of this graph but the declared external nodes; while the run goes, no publisher on those
    topics but the graph's own nodes, and one publisher each of /clock and of every applied topic
    (`graph_probe.applied_topics`). A publisher whose node's name discovery has not yet brought
    gets NAME_WAIT_S to be named before the run fails. `guests`: nodes the caller starts beside the
    graph and manages itself (a spare brought in through its lifecycle), exempt from both rules."""

    def __init__(self, probe, table, plan, domain_id, guests=()):
        from .graph_probe import applied_topics
        self.probe, self.domain_id = probe, domain_id
        self.guests = set(guests)
        self.own = {s.fqn for s in plan} | self.guests
        self.external = [s.fqn for s in plan if s.external] + list(guests)
        # a topic whose node the plan does not hold has someone else's publisher by design (a
        # player standing in for the road generator)
        self.ours = [t for t in table if t.publisher in self.own - self.guests]
        self.single = [T.CLOCK] + applied_topics(table)
        self.unnamed_since = None

    def problems(self, started):
        from .graph_probe import double_publishers, foreign_publishers
        p = self.probe
        found = foreign_publishers(self.ours, p.publishers_of, () if started else p.nodes(),
                                   allowed=self.own if started else self.external)
        hosts = lambda topic: [n for n in p.publishers_of(topic) if n not in self.guests]  # noqa: E731
        return found + [f"{t} is published by {' and '.join(n)}" for t, n in double_publishers(self.single, hosts).items()]

    def settled(self, started):
        """True when nothing mixes; False while an unnamed publisher is given time; raises
        LaunchError naming what mixes."""
        found = self.problems(started)
        if any("_NODE_NAME_UNKNOWN_" in f for f in found):
            now = time.monotonic()
            self.unnamed_since = self.unnamed_since or now
            if now - self.unnamed_since < NAME_WAIT_S:
                return False
        self.unnamed_since = None
        if found and started:
            raise LaunchError(f"another publisher joined this graph's topics in ROS domain {self.domain_id}: "
                              f"{'; '.join(found)}; the run would mix them")
        if found:
            raise LaunchError(f"ROS domain {self.domain_id} already has another graph or a stray publisher on this "
                              f"graph's topics: {'; '.join(found)}. Stop it, declare it with --external, or run "
                              "in another domain (--domain-id, or none to pick a free one)")
        return True

    def before_start(self, discovery_s):
        end = time.monotonic() + discovery_s
        while time.monotonic() < end or not self.settled(False):
            self.probe.spin_once(0.05)


def controller_nodes(plan):
    """The fully qualified names of the plan's body and strut controller nodes."""
    kinds = {NODES["body_controller"][0], NODES["strut_controller"][0]}
    return [s.fqn for s in plan if s.module in kinds]


def launch(plan, out_dir, domain_id, composed=False, timeout=None, echo=None, external_timeout=300.0,
           progress=None, guests=()):
    """Start the plan (but its external nodes), wait until the recorder has closed the bag, stop
    everything. `progress(acked_ns)`: called about every 0.05 s with the stamp [ns] the recorder
    last acknowledged (None before its first). `guests`: see `_Guard`.

    Returns {"nodes": [...], "external": [...], "dead": {fqn: exit code}, "wall_time_s"}; raises
    LaunchError when a critical node dies, another graph or a second publisher of an applied
    topic is in the domain, an external node does not come within `external_timeout` [s] or the
    run exceeds `timeout` [s] of wall time (counted from the start of the nodes),
    KeyboardInterrupt on Ctrl-C / SIGTERM (after the clean stop)."""
    from .graph_probe import GraphProbe
    from .node_base import HELD_START
    logs = os.path.join(out_dir, "logs")
    os.makedirs(logs, exist_ok=True)
    env = graph_env(domain_id)
    procs = {}
    stop = {"signal": None}

    def on_signal(signum, _frame):
        stop["signal"] = signum
        raise _Stop()  # interrupts the waits before tick 0 too; the signal recorded is what counts

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    dead = {}
    plan_path = os.path.join(out_dir, "composed.json")  # the composed process's plan, gone with it
    external = [s.fqn for s in plan if s.external]
    table = T.topics([s.fqn for s in plan])
    probe = None
    try:
        try:
            probe = GraphProbe(domain_id)
            probe.watch_lifecycle(controller_nodes(plan))
            guard = _Guard(probe, table, plan, domain_id, guests)
            if composed:
                with open(plan_path, "w") as f:
                    json.dump([asdict(s) for s in plan], f, indent=1)
                groups = [("composed", [sys.executable, "-m", "suspension_ros.launch", plan_path])]
            else:
                groups = [(s.fqn, [sys.executable, "-m", s.module] + s.ros_args + LOG_ARGS) for s in plan
                          if not s.external]
            # started now, held before rclpy (`node_base.held_start`): they import while the
            # domain is checked, and no participant of theirs is there to be checked
            for name, cmd in groups:
                log = open(os.path.join(logs, name.strip("/").replace("/", "_") + ".log"), "w")
                procs[name] = (subprocess.Popen(cmd, env={**env, HELD_START: "1"}, stdout=log,
                                                stderr=subprocess.STDOUT, stdin=subprocess.PIPE, bufsize=0,
                                                preexec_fn=die_with_parent), log)
            guard.before_start(DISCOVERY_S)
            _wait_for_external(probe, table, external, external_timeout, echo)
            guard.before_start(0.0)
            t0 = time.monotonic()
            _let_go(procs, b"go\n")
            recorder = "composed" if composed else "/metrics"
            checked, gone, watched, own = t0, set(), set(), {spec.fqn for spec in plan}
            while True:
                if stop["signal"] is not None:  # its _Stop was swallowed where it was raised
                    raise _Stop()
                for name, (proc, log) in procs.items():
                    rc = proc.poll()
                    if rc is None or name in dead:
                        continue
                    if name == recorder and rc == 0:
                        return {"nodes": [s.fqn for s in plan], "external": external, "dead": dead,
                                "wall_time_s": time.monotonic() - t0, "pids": [p.pid for p, _ in procs.values()]}
                    dead[name] = rc
                    if composed or name in CRITICAL:
                        raise LaunchError(f"node {name} exited with code {rc} before the run completed; "
                                          f"last lines of its log ({log.name}):\n{_tail(log.name)}")
                    probe.lose(name, "exited", f"process exited with code {rc}")
                    if echo:
                        echo(f"warning: node {name} exited with code {rc}; the plant treats its corner as a fault")
                if timeout is not None and time.monotonic() - t0 > timeout:
                    raise LaunchError(f"the run did not complete within {timeout:g} s of wall time "
                                      f"(logs in {logs})")
                probe.spin_once(0.05)
                if progress:
                    progress(probe.acked_ns)
                if time.monotonic() - checked > GRAPH_CHECK_S:
                    checked = time.monotonic()
                    guard.settled(True)
                    present = probe.nodes()
                    joined = {n for n in present if T.set_of(n) is not None} - own - watched
                    probe.watch_lifecycle(sorted(joined))   # a set that joined: its nodes are watched too
                    watched |= joined
                    left = (set(external) | watched) - present - gone
                    for node in sorted(left):
                        probe.lose(node, "left", "left the ROS graph")
                    if left and echo:
                        echo(f"warning: node {', '.join(sorted(left))} left the graph; the plant treats "
                             "its corner as a fault")
                    gone |= left
        except BaseException:
            if stop["signal"] is None:
                raise
            # a _Stop raised while rclpy's C++ calls back into Python (converting a message it
            # takes) comes out as pybind11's RuntimeError, not as itself
            raise KeyboardInterrupt(f"stopped by signal {stop['signal']}") from None
    finally:
        for s in old:
            signal.signal(s, signal.SIG_IGN)
        try:
            _let_go(procs, b"", wait=5.0)  # still held (a refused domain): they end, having joined nothing
            stop_all(procs, echo=echo)
        finally:
            for s, h in old.items():
                signal.signal(s, h)
            if composed and os.path.exists(plan_path):
                os.remove(plan_path)
            if probe is not None:
                probe.close()


def _let_go(procs, line, wait=0.0):
    """Write `line` to the stdin of each held process and close it (`node_base.held_start`: b"go\\n"
    starts it, anything else ends it); with `wait`, give those told to end up to `wait` [s] to
    finish their imports and do so (a SIGINT then would end them with a traceback in the log)."""
    told = []
    for proc, _ in procs.values():
        if proc.stdin is None or proc.stdin.closed:
            continue
        try:
            proc.stdin.write(line)
        except BrokenPipeError:  # it died held: its exit code says why
            pass
        proc.stdin.close()
        told.append(proc)
    end = time.monotonic() + wait
    for proc in told if wait else ():
        try:
            proc.wait(timeout=max(0.0, end - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass


#: what a node process (`stacks_on_signal`) answers by writing every thread's Python stack to its
#: stderr, its log: `stop_all` sends it to one that stopped on neither SIGINT nor SIGTERM
STACKS_SIGNAL = signal.SIGUSR1


def stacks_on_signal():
    """Write every thread's stack to stderr on STACKS_SIGNAL. faulthandler writes from the signal
    handler itself, so the log says where a process hangs even while its main thread is blocked
    in C++ (DDS), where a Python handler would never run."""
    import faulthandler
    faulthandler.register(STACKS_SIGNAL, all_threads=True)


def stop_all(procs, grace=5.0, echo=None):
    """SIGINT every live child, then SIGTERM, then STACKS_SIGNAL (its stacks into its log), then
    SIGKILL; waits for each (no zombies). A node that needed SIGKILL is named through `echo`: a
    stop that hangs would hide behind it."""
    steps = ((signal.SIGINT, grace), (signal.SIGTERM, 2.0), (STACKS_SIGNAL, 0.5), (signal.SIGKILL, 2.0))
    for sig, wait in steps:
        live = [p for p, _ in procs.values() if p.poll() is None]
        if not live:
            break
        if sig == STACKS_SIGNAL and echo:
            echo(f"warning: {', '.join(n for n, (p, _) in procs.items() if p in live)} stopped neither on SIGINT "
                 f"({grace:g} s) nor on SIGTERM (2 s): killed (where it hung: the stacks at the end of its log)")
        for p in live:
            try:
                p.send_signal(sig)
            except ProcessLookupError:
                pass
        end = time.monotonic() + wait
        for p in live:
            try:
                p.wait(timeout=max(0.0, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    for p, log in procs.values():
        try:
            p.wait(timeout=1.0)
        except subprocess.TimeoutExpired:
            pass
        log.close()


# ---------------------------------------------------------------- the composed process

def composed_main(plan_path):
    """Every node of the plan in this process, one EventsExecutor; exit 0 when the recorder is done."""
    import importlib

    import rclpy

    from . import intraprocess
    from .node_base import held_start, ignore_keyboard_interrupt, spin
    with open(plan_path) as f:
        everything = [NodeSpec(**d) for d in json.load(f)]
    plan = [spec for spec in everything if not spec.external]
    classes = [getattr(importlib.import_module(spec.module), spec.node_class) for spec in plan]
    held_start(classes)
    ignore_keyboard_interrupt()
    stacks_on_signal()
    fqns = [spec.fqn for spec in plan]
    # what an external node publishes goes through DDS: an in-process subscription would not hear it
    intraprocess.use(t.name for t in T.topics([s.fqn for s in everything])
                     if t.publisher in fqns or t.publisher == "every node")
    rclpy.init(args=["--ros-args"] + LOG_ARGS)
    nodes = []
    code = 0
    try:
        for spec, cls in zip(plan, classes):
            nodes.append(cls(args=spec.ros_args, cli_args=spec.ros_args))
        recorder = next(n for n in nodes if n.get_fully_qualified_name() == "/metrics")
        spin(nodes, until=lambda: recorder.done)
        code = 0 if recorder.done else 1
    except SystemExit as exc:
        print(exc, file=sys.stderr)
        code = 1
    finally:
        for n in reversed(nodes):
            try:
                n.close()
            finally:
                n.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    from .node_base import end_process
    end_process(composed_main(sys.argv[1]))
