"""`suspension-sil sweep`: Jc and Ja of several controllers over the noise power (the paper's
figures 3 and 4) or over a robustness axis at a fixed power."""

import csv
import json
import sys

import numpy as np

from suspension_bag import new_file, write_file
from suspension_config.scenario import OptionError, add_config_arguments, number, parameter_option
from suspension_controller import registry

from ..cli import add_force_option, out_dir, print_json
from ..cluster import default_workers, sweep_client
from ..plots import ratio_figure
from ..progress import Progress
from ..sweep import AXES, point_configs, report, sweep

#: the most points --power-range makes (each is a run of every controller and seed)
MAX_POINTS = 1000


def add_parser(sub):
    p = sub.add_parser("sweep", help="Jc/Ja over the noise power (figures 3 and 4) or a robustness axis")
    p.add_argument("--axis", default="power", choices=tuple(AXES),
                   help="what to vary (default %(default)s); other axes run at --fixed-power")
    p.add_argument("--values", type=number(), nargs="+", help="values of the axis (default: the axis' own)")
    p.add_argument("--power-range", type=number(min=0.0, min_exclusive=True), nargs=3, metavar=("PMIN", "PMAX", "N"),
                   default=(1e-4, 1.0, 13),
                   help=f"log-spaced powers for --axis power (default 1e-4 1 13; N at most {MAX_POINTS})")
    p.add_argument("--fixed-power", type=parameter_option("road_generator.power"), default=1e-2,
                   help="P for the other axes (default %(default)g)")
    p.add_argument("--seeds", type=number(int, min=1, max=1000), default=3,
                   help="seeds 1..N per point (default %(default)s, at most 1000)")
    p.add_argument("--duration", type=number(min=0.0, min_exclusive=True), default=10.0,
                   help="seconds per run (default %(default)g)")
    p.add_argument("--controllers", nargs="+", default=["sliding", "adaptive"], choices=registry.names(),
                   help="controllers against passive (default sliding adaptive)")
    add_config_arguments(p)
    g = p.add_argument_group("where the points run (default: this process)")
    where = g.add_mutually_exclusive_group()
    where.add_argument("--workers", type=number(int, min=1, max=4096), nargs="?", const=0, metavar="N",
                       help="on a local Dask cluster of N worker processes (N omitted: one per core)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 (every worker needs this "
                            "package installed)")
    p.add_argument("--quick", action="store_true", help="a small sweep for tests: 4 points, 1 seed, 2 s")
    p.add_argument("--json", action="store_true", help="print the sweep's JSON")
    p.add_argument("--out", default="out/sweep", metavar="DIR", help="folder for sweep.csv and PNGs")
    add_force_option(p, "sweep.csv, sweep.json and the PNGs")
    p.set_defaults(func=main)


def main(args):
    axis = AXES[args.axis]
    values = _values(args, axis)
    seeds, duration = list(range(1, args.seeds + 1)), args.duration
    if args.quick:
        values = [values[int(i)] for i in np.linspace(0, len(values) - 1, 4)]
        seeds, duration = [1], 2.0
    configs = point_configs(axis, values, seeds, args.controllers, duration, args.preset, args.params_file,
                            args.sets, fixed_power=args.fixed_power)
    stem = "" if args.axis == "power" else f"_{args.axis}"
    out = out_dir(args.out, ("sweep.csv", "sweep.json", f"Jc{stem}.png", f"Ja{stem}.png"),
                  [args.preset, *args.params_file], args.force)
    workers = default_workers() if args.workers == 0 else args.workers
    with sweep_client(workers, args.scheduler) as client:
        bar = Progress(len(values) * len(args.controllers), f"sweep {args.axis}")
        result = sweep(axis, values, seeds, args.controllers, duration, configs, progress=bar.advance, client=client)
        bar.close()
    with new_file(out / "sweep.csv", args.force, text=True) as f:
        writer = csv.DictWriter(f, fieldnames=list(max(result.rows, key=len)), restval="")
        writer.writeheader()
        writer.writerows(result.rows)
    data = report(result)
    write_file(out / "sweep.json", json.dumps(data, indent=2) + "\n", args.force)
    for key, name in (("Jc", "vertical"), ("Ja", "angular")):
        curves = {c: (np.array(d[key], dtype=float), np.array(d[f"{key}_seeds"], dtype=float))
                  for c, d in data["controllers"].items()}
        ratio_figure(values, curves, out / f"{key}{stem}.png", axis.label, f"{key} (passive = 1)",
                     f"{key}: body {name} acceleration against passive, {args.preset} preset"
                     + ("" if args.axis == "power" else f", P = {args.fixed_power:g}"), logx=axis.log,
                     overwrite=args.force)
    for c, d in data["controllers"].items():
        for fault in d["reference_faults"]:
            print(f"warning: {c}, {args.axis} = {fault['value']:g}, seed {fault['seed']}: the passive twin reached an "
                  f"impossible state ({fault['message']}); Jc and Ja are over the window before it (sweep.csv: "
                  "window_start_s, window_end_s)", file=sys.stderr)
    if args.json:
        print_json(data)
    else:
        for c, d in data["controllers"].items():
            line = f"{c:>9}: Jc " + " ".join(_fmt(v) for v in d["Jc"]) + " | Ja " + " ".join(_fmt(v) for v in d["Ja"])
            if "beats_passive" in d:
                line += f" | beats passive over {d['beats_passive']} ({d['beats_passive_decades']:.2f} decades)"
            print(line)
            for fault in d["faults"]:
                print(f"           {args.axis} = {fault['value']:g}, seed {fault['seed']}: {fault['message']}")
        print(f"written: {out / 'sweep.csv'}, {out / 'sweep.json'}, PNGs")


def _values(args, axis):
    """The values of the axis: --values, the --power-range for the power axis, else the axis' own.
    (Each is checked as a configuration by the sweep before its first run.)"""
    if args.values:
        return args.values
    if args.axis != "power":
        return list(axis.default_values)
    lo, hi, n = args.power_range
    if not float(n).is_integer() or n > MAX_POINTS:
        raise OptionError(f"--power-range {lo:g} {hi:g} {n:g}: N must be a whole number of points, 1 to {MAX_POINTS}")
    return list(np.logspace(np.log10(lo), np.log10(hi), int(n)))


def _fmt(v):
    return "  fail" if v is None else f"{v:.3f}"
