"""`suspension-sil report FILE`: the report of a recorded run from its bag alone (no graph):
every metric and the figure recomputed from the recorded messages, in run's report.json schema."""

import contextlib
import io
import json
import shlex
import sys
from pathlib import Path

from ..cli import FAILED, OK, add_force_option, check_outputs, out_dir, print_json

#: report.json keys only the launcher knew (how it ran the processes): null offline
LAUNCHER_ONLY = ("dead_nodes", "launcher_wall_time_s", "external")
#: what `report` writes in its --out
WRITES = ("report.json", "report.png")


def add_parser(sub):
    p = sub.add_parser("report", help="recompute a recorded run's report (metrics, figure) from its bag alone")
    p.add_argument("file", help="a bag recorded by `suspension-sil run`")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="folder for report.json and report.png (default: offline_report/ beside the bag)")
    p.add_argument("--json", action="store_true", help="print report.json instead of the summary")
    add_force_option(p, "report.json and report.png")
    p.set_defaults(func=main)


def recorded_run_options(command_line):
    """The options `suspension-sil run` was given, parsed again from the recorded command line
    (None if it is not a run's or does not parse with this version)."""
    from ..cli import parser
    words = shlex.split(command_line or "")
    if words[1:2] != ["run"]:
        return None
    try:
        with contextlib.redirect_stderr(io.StringIO()):
            return parser().parse_args(words[1:])
    except SystemExit:
        return None


def offline_report(path):
    """The report dict of the run recorded in `path`, as `run` wrote it (traces included), once
    every file of the bag is verified whole (`suspension_bag.check_intact`)."""
    from suspension_bag import check_intact
    from suspension_config.recorded_run import bag_config, run_metadata

    from ..report import build_report
    check_intact(path)
    meta = run_metadata(path)
    config = bag_config(path)
    controller, mode, duration = meta["controller"], meta["mode"], float(meta["duration_s"])
    report = build_report(path, config, controller, mode, json.loads(meta["nodes"]), duration)
    road = config.nodes["road_generator"]
    options = recorded_run_options(meta.get("command_line"))
    # the recorder writes the domain it ran in (older bags: the command line, null without --domain-id)
    domain = int(meta["domain_id"]) if "domain_id" in meta else getattr(options, "domain_id", None)
    report.update(preset=getattr(options, "preset", None), road=road["kind"], power=road["power"],
                  seed=road["seed"], composed=getattr(options, "composed", None), domain_id=domain,
                  **{k: None for k in LAUNCHER_ONLY})
    return report


def main(args):
    from ..report import ReportError, write_report
    from .simulate import reference_warning, summary
    bag = Path(args.file)
    out = Path(args.out or (bag if bag.is_dir() else bag.parent) / "offline_report")
    check_outputs(out, WRITES, [bag], args.force)  # before the work of reading the bag
    try:
        report = offline_report(bag)
    except ReportError as exc:
        print(f"suspension-sil report: {bag}: {exc}", file=sys.stderr)
        return FAILED
    # created after the bag is read: a folder beside a file that is no run's bag would be litter
    out = out_dir(out, WRITES, [bag], args.force)
    report = write_report(report, out, args.force)
    warning = reference_warning(report)
    if warning:
        print(warning, file=sys.stderr)
    if args.json:
        print_json(report)
        return OK
    print(summary(report))
    print(f"  recomputed from {bag} alone; written: {out / 'report.json'}, {out / 'report.png'}")
    return OK
