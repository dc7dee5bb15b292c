"""The `suspension-sil` command: one entry, one subcommand per job."""

import argparse
import json
import sys
import warnings
from pathlib import Path

from suspension_plant.plant import PlantFault

from .config import ConfigError
from .simulate import NoEquilibrium

COMMANDS = ("simulate", "sweep", "stability", "run", "swap", "bag")


def main(argv=None):
    parser = argparse.ArgumentParser(prog="suspension-sil", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    from . import commands
    for name in COMMANDS:
        getattr(commands, name).add_parser(sub)
    args = parser.parse_args(argv)
    warnings.simplefilter("always")
    warnings.showwarning = _show_warning
    try:
        return args.func(args) or 0
    except ConfigError as exc:
        print(f"suspension-sil {args.command}: configuration error: {exc}", file=sys.stderr)
        return 2
    except (PlantFault, NoEquilibrium) as exc:
        print(f"suspension-sil {args.command}: the run stopped: {exc}", file=sys.stderr)
        return 3


def _show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"warning: {message}", file=sys.stderr)


def print_json(obj):
    print(json.dumps(obj, indent=2))


def out_dir(path):
    """The output folder, created."""
    p = Path(path)
    p.mkdir(parents=True, exist_ok=True)
    return p
