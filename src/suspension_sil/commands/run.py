"""`suspension-sil run`: the ROS 2 graph on a scenario (lockstep or real time), recorded and reported."""

import argparse
import datetime
import json
import shlex
import sys
from pathlib import Path

from suspension_bag import write_file
from suspension_config.scenario import add_scenario_arguments, number, option, scenario_config, scenario_inputs
from suspension_ros.launch import domain_id

from ..cli import (
    BAD_INPUT,
    DISK_FULL,
    FAILED,
    INTERRUPTED,
    OK,
    add_force_option,
    add_live_option,
    os_problem,
    out_dir,
    print_json,
    probe_write,
)

#: the files a run writes in its --out (and the folder logs/)
WRITES = ("params.yaml", "run.mcap", "report.json", "report.png", "foxglove_layout.json")


def add_parser(sub):
    p = sub.add_parser("run", help="run the ROS 2 graph (one process per node), record run.mcap, write a report")
    add_scenario_arguments(p)
    p.add_argument("--realtime", action="store_true", help="pace the plant to wall time (default: lockstep)")
    p.add_argument("--composed", action="store_true", help="every node in one process (EventsExecutor)")
    p.add_argument("--domain-id", type=option(domain_id), default=None, metavar="D",
                   help="ROS_DOMAIN_ID, 0..232 (default: a free one); discovery is localhost only "
                        "unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise")
    p.add_argument("--out", default=None, metavar="DIR", help="folder for run.mcap, report.json, report.png, logs/ "
                   "(default runs/<timestamp>)")
    add_force_option(p, "the files of an earlier run in --out (run.mcap, report.json, report.png, params.yaml, "
                        "foxglove_layout.json, logs/)")
    p.add_argument("--timeout", type=number(min=0.0, min_exclusive=True), default=None, metavar="S",
                   help="fail if the run takes longer than this wall time (default: lockstep never, it waits "
                        "for its nodes while they live; real time 60 s + 2 x duration)")
    p.add_argument("--json", action="store_true", help="print report.json instead of the summary")
    p.add_argument("--standby", action="append", default=[], metavar="CONTROLLER",
                   help="also run this controller's set as a hot standby under /<CONTROLLER> (repeatable)")
    p.add_argument("--swap-at", action="append", default=[], type=_swap, metavar="T:SET",
                   help="swap to controller set SET at sim time T [s] (repeatable; SET is started as a standby)")
    p.add_argument("--fault", action="append", default=[], metavar="SPEC",
                   help="inject a fault where a topic is received, e.g. /fr/strut_state.stroke:noise=1e-4 or "
                        "/fl/valve_command:drop=0.1,seed=3 (repeatable; see docs/graph.md)")
    add_live_option(p, "every topic the recorder records, and the comfort indices,")
    p.add_argument("--external", action="append", default=[], metavar="FQN",
                   help="do not start this controller node, e.g. /fr/strut_controller or /body_controller: "
                        "wait for yours (docs/controller_nodes.md) and run with it (repeatable)")
    p.add_argument("--external-set", action="append", default=[], metavar="NAME",
                   help="as --external for every node of controller set NAME (the controller under test or a "
                        "--standby set; repeatable)")
    p.add_argument("--external-timeout", type=number(min=0.0, min_exclusive=True, max=86400.0), default=300.0, metavar="S",
                   help="wall time to wait for the external nodes before the run starts (default 300 s)")
    p.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    p.set_defaults(func=main)


def road_from_args(bag):
    """--ros-args that make the road generator publish the road recorded in `bag` (none without one)."""
    if not bag:
        return ()
    return [("/road_generator", ["-p", "road_from:=" + json.dumps(str(Path(bag).resolve()))])]


def live_args(address):
    """--ros-args that make the recorder serve the live view at `address` (none without one)."""
    return [("/metrics", ["-p", "live:=" + json.dumps(address)])] if address else []


def mismatched_topics(report):
    """{topic: entry} of the report's topics whose recorded count is not the expected one (a topic
    whose publisher never said how many it sent, e.g. a killed node's, has no expectation)."""
    return {t: v for t, v in report["topics"].items() if v["expected"] is not None and v["expected"] != v["recorded"]}


#: node-local parameters of the plant (`suspension_ros.plant_run`), not of the configuration, that
#: `--set plant.KEY=VALUE` gives /plant on its command line (params.yaml does not hold them); the
#: passive reference the recorder steps has no timeouts (it steps on each road sample)
PLANT_LOCAL = ("command_timeout", "startup_timeout", "input_timeout")


def plant_local_sets(sets):
    """(the --set strings of the configuration, the --ros-args `extra` of the plant) of `sets`:
    plant.KEY=VALUE with KEY in PLANT_LOCAL goes to /plant as -p KEY:=VALUE,
    checked by the plant's own Param; ConfigError naming the --set if the value is refused."""
    import yaml

    from suspension_config.loader import ConfigError
    from suspension_controller import registry
    from suspension_ros.plant_run import run_parameters
    params = {p.key: p for p in run_parameters(registry.names()) if p.key in PLANT_LOCAL}
    rest, args = [], []
    for text in sets:
        name, _, raw = text.partition("=")
        section, _, key = name.strip().partition(".")
        if section != "plant" or key not in params:
            rest.append(text)
            continue
        try:
            value = params[key].normalise(yaml.safe_load(raw))
        except (ValueError, yaml.YAMLError) as exc:
            raise ConfigError(f"--set {text}: plant.{key}: {' '.join(str(exc).split())}") from None
        args += ["-p", f"{key}:={value!r}"]
    return rest, [("/plant", args)] if args else []


def _swap(text):
    from suspension_ros.command_selector import parse_swap
    try:
        return parse_swap(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def main(args):
    import warnings
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    from suspension_bag import read_metadata
    from suspension_controller.closed_loop import check_controllers
    from suspension_ros.launch import LaunchError, free_domain, graph_plan, launch
    from suspension_ros.live_view import summary_text, write_layout

    from ..progress import RunProgress
    from ..report import ReportError, build_report, write_report
    from .simulate import reference_warning, summary

    args.sets, plant_args = plant_local_sets(args.sets)
    config = scenario_config(args)
    standby = args.standby + [name for _, name in args.swap_at]
    check_controllers(config, [args.controller, *standby], graph=True)
    out = Path(args.out or Path("runs") / datetime.datetime.now().strftime("%Y%m%d-%H%M%S"))
    command_line = "suspension-sil " + shlex.join(sys.argv[1:])
    from suspension_controller import registry
    from suspension_ros import topics as T
    from suspension_ros.command_selector import swap_ticks
    from suspension_ros.fault_injection import FaultSpecError, received_specs
    unknown = [name for name in standby if name not in registry.names()]
    try:
        if unknown:
            raise ValueError(f"unknown controller {unknown[0]!r}; known: {', '.join(registry.names())}")
        plan = graph_plan(args.controller, args.duration, out / "params.yaml", out / "run.mcap", args.realtime,
                          command_line, standby=standby, swap_at=args.swap_at, faults=args.fault,
                          extra=[*road_from_args(args.road_from), *live_args(args.live), *plant_args],
                          external=args.external + [f"set:{name}" for name in args.external_set])
        rate = config.shared["control_rate_hz"]
        swap_ticks(args.swap_at, [args.controller] + standby, 1.0 / rate, int(round(args.duration * rate)))
        # the recorder receives every topic but records it clean: a fault only it would see does nothing
        received_specs(args.fault, {t.name for t in T.topics([s.fqn for s in plan])
                                    if set(t.subscribers) - {"/metrics"}})
    except (ValueError, FaultSpecError) as exc:
        print(f"suspension-sil run: {exc}", file=sys.stderr)
        return BAD_INPUT
    # every file of the run, those the recorder (run.mcap) and the launcher (logs/, composed.json:
    # written, then removed) write too: checked here, before any node starts
    out = out_dir(out, WRITES + (("composed.json",) if args.composed else ()), scenario_inputs(args), args.force,
                  folders=("logs",))
    write_file(out / "params.yaml", config.to_ros_yaml(), args.force)
    write_layout(out / "foxglove_layout.json", config, args.force)  # before the run: a live viewer can import it
    try:
        domain = free_domain() if args.domain_id is None else args.domain_id
    except LaunchError as exc:
        print(f"suspension-sil run: {exc}", file=sys.stderr)
        return FAILED
    timeout = args.timeout if args.timeout is not None else 60.0 + 2.0 * args.duration if args.realtime else None
    mode = "realtime" if args.realtime else "lockstep"
    if not args.json:
        print(f"graph: {len(plan)} nodes{' in one process' if args.composed else ''}, {mode}, domain {domain}, "
              f"{args.duration:g} s of {args.controller} on the {args.road} road; out {out}"
              + (f"; live view on ws://{args.live}" if args.live else ""), flush=True)
    bar = None if args.quiet else RunProgress(args.duration, 1.0 / rate)
    try:
        try:
            launched = launch(plan, str(out), domain, composed=args.composed, timeout=timeout,
                              echo=lambda m: print(bar.interrupt() if bar else "", m, sep="", file=sys.stderr),
                              external_timeout=args.external_timeout, progress=bar and bar.update)
        finally:
            if bar:
                bar.close()
        report = build_report(out / "run.mcap", config, args.controller, mode, launched["nodes"], args.duration)
    except (LaunchError, ReportError) as exc:
        print(f"suspension-sil run: {_launch_problem(exc, out)}", file=sys.stderr)
        return FAILED
    except KeyboardInterrupt as exc:
        print(f"suspension-sil run: interrupted ({exc}); every node stopped; partial bag in {out / 'run.mcap'}",
              file=sys.stderr)
        return INTERRUPTED
    report.update(preset=args.preset, road=args.road, power=args.power, seed=args.seed,
                  composed=args.composed, domain_id=domain, dead_nodes=launched["dead"], external=launched["external"],
                  launcher_wall_time_s=launched["wall_time_s"])
    if args.live:
        report["live_view"] = json.loads(read_metadata(out / "run.mcap")["suspension_sil"]["live_view"])
    report = write_report(report, out, args.force)
    warning = reference_warning(report)
    if warning:
        print(warning, file=sys.stderr)
    for r in report["swap_refusals"]:
        print(f"suspension-sil run: the swap to {r['to']} at t = {r['t']:g} s was refused: {r['reason']}",
              file=sys.stderr)
    bad = mismatched_topics(report)
    for t, v in bad.items():
        print(f"suspension-sil run: {t}: {v['recorded']} messages recorded, {v['expected']} expected", file=sys.stderr)
    failed = FAILED if report["swap_refusals"] or bad else OK
    if args.json:
        print_json(report)
        return failed
    print(summary({"controller": args.controller, "preset": args.preset, "road": args.road, "power": args.power,
                   "seed": args.seed, "duration_s": args.duration, **report}))
    rtf = report["real_time_factor"]
    print(f"  {mode}: real-time factor {rtf:.2f}; {sum(v['recorded'] for v in report['topics'].values())} messages "
          f"on {len(report['topics'])} topics, " + ("none dropped" if not bad else f"MISMATCH {bad}"))
    if report["faults"]:
        shown = report["faults"][:6]
        print(f"  faults ({len(report['faults'])}): " + "; ".join(
            f"{f['corner']} {f['kind']} {f['start']:.3f}-{f['end']:.3f} s" for f in shown)
            + ("; ... (all in report.json)" if len(report["faults"]) > len(shown) else ""))
    if mode == "realtime":
        t = report["timing"]
        print(f"  jitter mean {1e6 * t.get('jitter_mean_s', 0):.0f} us, p99 {1e6 * t.get('jitter_p99_s', 0):.0f} us, "
              f"deadline misses {t.get('deadline_misses')}, missed commands {t.get('missed_commands')}")
    if args.live:
        print("  " + summary_text(report["live_view"]))
    print(f"  written: {out / 'run.mcap'}, {out / 'report.json'}, {out / 'report.png'}, "
          f"{out / 'foxglove_layout.json'}")
    return failed


def _launch_problem(exc, out):
    """The failure of a run in one line when the disk is full: a node that died writing to a full
    disk could not write its log either, so the launcher's "last lines of its log" are empty."""
    try:
        probe_write(out)
    except OSError as full:
        if full.errno in DISK_FULL:
            return f"{os_problem(full, out)}: {str(exc).split('; last lines of its log')[0]}"
    return str(exc)
