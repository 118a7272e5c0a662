"""The command line itself: --version from the package metadata, --help with examples."""

from __future__ import annotations

import importlib.metadata

import pytest

from xrae_jsbsim.cli import COMMAND_MODULES, EXAMPLES, build_parser, main


def test_version_is_the_installed_distributions(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out == f"xrae-jsbsim {importlib.metadata.version('xrae-jsbsim')}\n"


def test_every_subcommand_has_examples():
    registered = set(build_parser()._subparsers._group_actions[0].choices)  # type: ignore[union-attr]
    assert registered == set(COMMAND_MODULES) == set(EXAMPLES)


@pytest.mark.parametrize("command", COMMAND_MODULES)
def test_help_ends_with_examples_of_the_command(capsys, command):
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    tail = out.split("examples:\n", 1)[1].splitlines()
    assert tail and all(line.startswith(f"  xrae-jsbsim {command}") for line in tail)
