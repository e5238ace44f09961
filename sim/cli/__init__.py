"""The `xnav` command. Each subcommand is a module that defines

    HELP: str                          one line for `xnav --help`
    def add_arguments(parser) -> None  its options
    def run(args) -> int               the work; returns the exit status

The simulator's own live in `sim.cli.<name>`. Other packages register theirs as entry points of
the group ``xnav.commands`` (name = subcommand, value = module), e.g. in pyproject.toml

    [project.entry-points."xnav.commands"]
    hil = "hil_stub.cli"

so `sim` never imports the packages above it. `xnav --help` imports every subcommand module, so
those keep their heavy dependencies (PINT, astropy, scipy.stats, matplotlib, the closed loop and
its world) inside `run`, each with its cost beside it; numpy and the small project modules they
import at the top.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ephemeris.errors import DataError, InputError
from sim.cli.astropy_offline import configure_astropy_at_import

# Order shown in `xnav --help` (registered subcommands follow, by name).
SUBCOMMANDS = ("run", "ensemble", "replay", "compare", "catalog", "trajectory", "toa", "phases",
               "template", "paper", "budget", "covariance", "trade", "par")
ENTRY_POINT_GROUP = "xnav.commands"


def _registered():
    """(name, module) of the subcommands other packages register as entry points."""
    from importlib.metadata import entry_points  # lazy: ~0.03 s, only for the full parser

    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        if ep.name in SUBCOMMANDS:
            raise ValueError(f"entry point {ENTRY_POINT_GROUP}:{ep.name} ({ep.value}) clashes "
                             f"with the built-in subcommand {ep.name!r}")
        yield ep.name, ep.load()


def _available():
    for name in SUBCOMMANDS:
        yield name, importlib.import_module(f"sim.cli.{name}")
    yield from _registered()


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The `xnav` parser; with `only` (a built-in subcommand's name) that subcommand's alone:
    `xnav run ...` parses the same without importing the other subcommands' modules and
    reading the installed entry points (~0.08 s)."""
    parser = argparse.ArgumentParser(
        prog="xnav", description="X-ray pulsar navigation: flight software, simulator and analysis")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    chosen = ([(only, importlib.import_module(f"sim.cli.{only}"))] if only in SUBCOMMANDS
              else _available())
    for name, module in chosen:
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv=None) -> int:
    configure_astropy_at_import()          # offline whichever command imports astropy
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(only=argv[0] if argv else None)
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        from sim.cli.checks import check_args  # lazy: ~40 ms (scenario limits), not for --help

        check_args(args)
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        print("xnav: interrupted", file=sys.stderr)
        return 130
    except (InputError, DataError) as exc:
        # The user's to fix (a file, a flag, the installation): one line, the message says what
        # and where. Anything else is a fault of the program and keeps its traceback.
        print(f"xnav {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
