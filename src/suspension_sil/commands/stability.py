"""`suspension-sil stability`: the paper's section 4 check of the decomposed lower level."""

import sys

import numpy as np

from suspension_config.loader import load_config
from suspension_config.scenario import add_config_arguments

from ..cli import PHYSICS, print_json


def add_parser(sub):
    p = sub.add_parser("stability", help="eigenvalues of the decomposed lower-level model (paper section 4)")
    add_config_arguments(p)
    p.add_argument("--corner", type=int, default=3, choices=(1, 2, 3, 4), help="Table 1 corner (default 3)")
    p.add_argument("--json", action="store_true", help="print the JSON report")
    p.set_defaults(func=main)


def main(args):
    from suspension_plant import parameters
    from suspension_plant.stability import stability_report
    config = load_config(args.preset, args.params_file, args.sets)
    from suspension_controller import registry
    gain = registry.get("sliding").own_section("strut_controller", config.nodes["strut_controller"])["barrier_gain"]  # the paper's law
    try:
        report = stability_report(parameters.pack(config.shared), gain, corner=args.corner - 1)
    except (ValueError, np.linalg.LinAlgError) as exc:  # a valid configuration far from a car: a wheel off the road
        print(f"suspension-sil stability: corner {args.corner}: the decomposed lower level has no equilibrium "
              f"or eigenvalues on this car: {exc}", file=sys.stderr)
        return PHYSICS
    if args.json:
        print_json(report)
        return
    print(f"decomposed lower level, corner {args.corner}, barrier gain a = {gain:g} N")
    eq = report["equilibrium"]
    print(f"  equilibrium z_us = {eq['z_us']:.8f} m, p_a = {eq['p_a']:.6g} Pa (paper: -0.01027137138 m, 2.767292166e6 Pa)")
    for key in ("eigenvalues", "eigenvalues_without_mass_division", "paper_eigenvalues"):
        print(f"  {key}: " + ", ".join(f"{re:.6g}{im:+.6g}j" for re, im in report[key]))
    print("  " + report["notes"])
