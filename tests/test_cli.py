"""The command line's habits: --version, -q/-v on either side of the subcommand, help for every
argument, and main(argv) returning the exit code."""

from __future__ import annotations

import argparse
import gc
import importlib.metadata
import sys
import tomllib

import pytest
from conftest import EXAMPLES, ROOT

import aspiration
from aspiration.cli import EXIT_BAD_INPUT, EXIT_OK, _parser, entry, main

pytestmark = pytest.mark.fast


def test_version_is_one_string_written_once(capsys):
    assert main(["--version"]) == EXIT_OK
    assert capsys.readouterr().out.strip() == f"aspirate {aspiration.__version__}"
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert "version" not in project and "version" in project["dynamic"]  # pyproject reads aspiration.__version__
    assert importlib.metadata.version("aspiration") == aspiration.__version__


@pytest.mark.parametrize(
    "argv",
    [
        ["-q", "run", "x.yaml"],
        ["run", "-q", "x.yaml"],
        ["run", "x.yaml", "--quiet"],
        ["sweep", "-q", "x.yaml"],
        ["fit", "x.yaml", "-q"],
        ["table", "-q"],
        ["plot", "results", "-q"],
        ["check", "-q", "x.yaml"],
    ],
)
def test_quiet_is_accepted_before_and_after_the_subcommand(argv):
    args = _parser().parse_args(argv)
    assert args.quiet is True and args.verbose is False


def test_verbose_after_the_subcommand_reaches_the_logger(capfd):
    """-v after the subcommand is not overwritten by the subcommand's own default."""
    import logging

    assert main(["check", str(EXAMPLES / "elastic.yaml"), "-v"]) == EXIT_OK
    assert logging.getLogger("aspiration").level == logging.DEBUG
    assert main(["-v", "check", str(EXAMPLES / "elastic.yaml"), "-q"]) == EXIT_OK  # both given: quiet loses to -v
    assert logging.getLogger("aspiration").level == logging.DEBUG
    assert main(["check", str(EXAMPLES / "elastic.yaml"), "-q"]) == EXIT_OK
    assert logging.getLogger("aspiration").level == logging.ERROR


def _actions(parser: argparse.ArgumentParser, prefix: str = "aspirate"):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _actions(sub, f"{prefix} {name}")
        elif not isinstance(action, argparse._HelpAction):
            yield prefix, action


def test_every_argument_of_every_command_has_help():
    undocumented = [f"{where} {action.dest}" for where, action in _actions(_parser()) if not action.help]
    assert not undocumented
    commands = {where for where, _ in _actions(_parser())}
    assert {
        "aspirate run",
        "aspirate check",
        "aspirate plot",
        "aspirate sweep",
        "aspirate fit",
        "aspirate table",
    } <= commands


def test_main_returns_the_exit_code_for_usage_errors_and_help(capsys):
    assert main([]) == EXIT_BAD_INPUT
    assert main(["run"]) == EXIT_BAD_INPUT  # no config
    assert main(["frobnicate"]) == EXIT_BAD_INPUT
    assert main(["run", "--help"]) == EXIT_OK
    assert "the scene, a YAML file" in capsys.readouterr().out


def test_the_console_script_exits_with_mains_code_after_freezing_the_heap(monkeypatch, capsys):
    """Frozen, the interpreter's teardown skips its full collections (aspiration.cli.entry)."""
    frozen = []
    monkeypatch.setattr(sys, "argv", ["aspirate", "--version"])
    monkeypatch.setattr(gc, "freeze", lambda: frozen.append(True))
    with pytest.raises(SystemExit) as stopped:
        entry()
    assert stopped.value.code == EXIT_OK and frozen == [True]
    assert capsys.readouterr().out.startswith("aspirate ")
