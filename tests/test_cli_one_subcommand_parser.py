"""`xnav <built-in> ...` builds that subcommand's parser alone: the same help and the same parse
as the full parser, without importing the other subcommands' modules."""

import json
import subprocess
import sys

import pytest

from sim.cli import SUBCOMMANDS, build_parser


def _subparser(parser, name):
    action = next(a for a in parser._actions if a.dest == "command")
    return action.choices[name]


@pytest.mark.parametrize("name", ["run", "ensemble", "par"])
def test_the_same_help_and_parse_as_the_full_parser(name):
    full, alone = build_parser(), build_parser(only=name)
    assert _subparser(alone, name).format_help() == _subparser(full, name).format_help()
    if name == "run":
        argv = ["run", "--seed", "3", "--days", "2", "--quiet"]
        assert vars(alone.parse_args(argv)) == vars(full.parse_args(argv))


def test_only_the_named_subcommand_is_imported():
    code = ("import json, sys; from sim.cli import build_parser; build_parser(only='run'); "
            "print(json.dumps([m for m in sys.modules if m.startswith('sim.cli.')]))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout
    loaded = {m.split(".")[2] for m in json.loads(out)}
    assert "run" in loaded and not loaded & (set(SUBCOMMANDS) - {"run"})
