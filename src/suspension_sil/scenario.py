"""The scenario options shared by every command that runs the car (one parser, documented once),
and what they resolve to: a validated configuration and a road."""

import argparse

from road_generator import make_road
from suspension_controller import registry

from .config import load_config

DEFAULTS = {"controller": "sliding", "preset": "paper", "road": "paper", "power": 1e-2,
            "duration": 10.0, "seed": 1}


def add_config_arguments(group):
    """The configuration options: preset, params files, --set overrides."""
    group.add_argument("--preset", default=DEFAULTS["preset"],
                       help="parameter preset: paper, realistic or a YAML path (default %(default)s)")
    group.add_argument("--params-file", action="append", default=[], metavar="FILE",
                       help="ROS 2 parameter YAML overlaying the preset (repeatable)")
    group.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="sets",
                       help="override one parameter, e.g. valve.max_flow=5e-4 or road_generator.gain=1e-4 "
                            "(repeatable, applied last)")
    return group


def add_scenario_arguments(parser):
    """Add the scenario options to an argparse parser (simulate, run, ...)."""
    g = parser.add_argument_group("scenario")
    g.add_argument("--controller", default=DEFAULTS["controller"], choices=registry.names(),
                   help="controller under test (default %(default)s)")
    g.add_argument("--road", default=DEFAULTS["road"], choices=("paper", "iso8608", "event"),
                   help="road kind (default %(default)s); its details come from road_generator.*")
    g.add_argument("--power", type=float, default=DEFAULTS["power"],
                   help="noise power P of the paper road [W] (default %(default)g)")
    g.add_argument("--duration", type=_positive, default=DEFAULTS["duration"],
                   help="simulated time [s] (default %(default)g)")
    g.add_argument("--seed", type=int, default=DEFAULTS["seed"], help="road seed (default %(default)s)")
    add_config_arguments(g)
    return parser


def _positive(text):
    value = float(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def scenario_config(args):
    """The validated configuration of the scenario options: the preset, the params files, the
    --set overrides, and the road options written into the road_generator section (so that a
    recorded parameter set says exactly what ran)."""
    sets = [f"road_generator.kind={args.road}", f"road_generator.power={args.power!r}",
            f"road_generator.seed={args.seed}"]
    return load_config(args.preset, args.params_file, sets + list(args.sets))


def scenario_road(config, duration):
    """Road heights (n+1, 4) [m] of the configuration's road_generator section."""
    return make_road(config.nodes["road_generator"], config.shared, duration)
