"""`suspension-sil standby start NAME`: a controller set joins a running graph, as a hot standby.

It reads the running plant's parameter file, duration and node list (its parameters `preset`,
`duration`, `graph`), starts the set's nodes (a body controller if the law has a body level, four
strut controllers) under /NAME, and stays with them until they end with the run (Ctrl-C stops
them). The plant and the recorder find the set once its four valve commands appear: from then on
it is a standby like one started with `run --standby` (lockstep waits for it only once it keeps
up; its topics are recorded), and `suspension-sil swap --to NAME` selects it. Your own nodes that
publish /NAME/<c>/valve_command for the four corners are a set NAME in the same way.
"""

import os
import re
import signal
import subprocess
import sys

from suspension_config.scenario import number, option
from suspension_controller import registry
from suspension_plant.corners import CORNERS
from suspension_ros.launch import (
    LOG_ARGS,
    common_args,
    die_with_parent,
    domain_id,
    graph_env,
    set_specs,
    stop_all,
)

from ..cli import BAD_INPUT, FAILED, INTERRUPTED, OK

#: a set's name is one ROS name segment (its namespace /NAME)
NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def add_parser(sub):
    p = sub.add_parser("standby", help="start a controller set in a running graph (a hot standby to swap to)")
    actions = p.add_subparsers(dest="action", required=True)
    s = actions.add_parser("start", help="start a controller set's nodes under /NAME in the running graph")
    s.add_argument("name", metavar="NAME", help="the set's name and namespace /NAME, e.g. adaptive")
    s.add_argument("--controller", choices=registry.names(), default=None,
                   help="the set's controller (default: NAME, if it names one)")
    s.add_argument("--domain-id", type=option(domain_id), default=None, metavar="D",
                   help="ROS_DOMAIN_ID of the graph, 0..232 (default: $ROS_DOMAIN_ID, else 0)")
    s.add_argument("--out", default=None, metavar="DIR",
                   help="folder for the nodes' logs (default: the run's folder, beside its parameter file)")
    s.add_argument("--timeout", type=number(min=0.0, min_exclusive=True), default=30.0, metavar="S",
                   help="give up if the running plant does not answer within S s (default %(default)g)")
    s.set_defaults(func=main)


def refusal(name, controller):
    """Why a set `name` of `controller` (None: not given) cannot be started (None: it can)."""
    if not NAME.fullmatch(name) or name in CORNERS or name == "passive":
        return (f"set name {name!r}: one ROS name segment (a letter, then letters, digits, _), not a corner "
                "or 'passive'")
    if controller is None:
        return f"set name {name!r} is not a controller; say which with --controller ({', '.join(registry.names())})"
    return None


def in_graph(name, root, graph):
    """Whether a set `name` is in a graph whose set under test runs `root` and whose nodes are `graph`."""
    return name == root or any(n.startswith(f"/{name}/") for n in graph)


def main(args):
    from .swap import SwapClient, graph_domain
    domain = graph_domain(args.domain_id, "standby")
    if domain is None:
        return BAD_INPUT
    controller = args.controller or (args.name if args.name in registry.names() else None)
    reason = refusal(args.name, controller)
    if reason:
        print(f"suspension-sil standby: {reason}", file=sys.stderr)
        return BAD_INPUT
    client = SwapClient(domain)
    try:
        try:
            preset, duration, root = (client.parameter("/plant", key, args.timeout)
                                      for key in ("preset", "duration", "controller"))
            graph = list(client.parameter("/plant", "graph", args.timeout)) + sorted(client.nodes())
        except TimeoutError as exc:
            print(f"suspension-sil standby: no running graph in ROS domain {domain}: {exc}", file=sys.stderr)
            return FAILED
        if in_graph(args.name, root, graph):
            print(f"suspension-sil standby: controller set {args.name!r} is in the graph already", file=sys.stderr)
            return BAD_INPUT
        ns = f"/{args.name}"
        mine = [spec.fqn for spec in set_specs(controller, ns, [])]
        specs = set_specs(controller, ns, common_args(preset, duration, dict.fromkeys(graph + mine)))
        logs = os.path.join(args.out or os.path.dirname(preset), "logs")
        try:
            os.makedirs(logs, exist_ok=True)
        except OSError as exc:
            print(f"suspension-sil standby: cannot write the logs to {logs}: {exc.strerror}", file=sys.stderr)
            return FAILED
        return _supervise(specs, domain, logs, args.name, controller, client)
    finally:
        client.close()


def _supervise(specs, domain, logs, name, controller, client):
    """Start the set's nodes; stop them once the run has ended (the plant left the graph), on
    Ctrl-C, or when one of them exits."""
    procs = {}
    stopped = {}

    def on_signal(signum, _frame):
        stopped["signal"] = signum

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        for spec in specs:
            log = open(os.path.join(logs, f"standby_{spec.fqn.strip('/').replace('/', '_')}.log"), "w")
            procs[spec.fqn] = (subprocess.Popen([sys.executable, "-m", spec.module] + spec.ros_args + LOG_ARGS,
                                                env=graph_env(domain), stdout=log, stderr=subprocess.STDOUT,
                                                stdin=subprocess.DEVNULL, preexec_fn=die_with_parent), log)
        print(f"controller set {name} ({controller}): {len(specs)} nodes under /{name}; once it keeps up, "
              f"`suspension-sil swap --to {name}` selects it (logs in {logs})", file=sys.stderr, flush=True)
        # the controller nodes run until they are stopped, as in a launched graph: here when the run is over
        while "signal" not in stopped and all(p.poll() is None for p, _ in procs.values()) \
                and "/plant" in client.nodes(settle=0.5):
            pass
    finally:
        stop_all(procs, echo=lambda line: print(f"suspension-sil standby: {line}", file=sys.stderr))
        for s, h in old.items():
            signal.signal(s, h)
    if "signal" in stopped:
        return INTERRUPTED
    failed = {fqn: p.returncode for fqn, (p, _) in procs.items() if p.returncode not in (0, -signal.SIGINT)}
    if failed:
        print("suspension-sil standby: " + "; ".join(f"{fqn} exited with code {rc}" for fqn, rc in failed.items()),
              file=sys.stderr)
        return FAILED
    return OK
