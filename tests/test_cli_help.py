"""Every command's --help shows its help texts as written: units in brackets are kept."""

import re
import typing

import pytest
from typer.models import ParameterInfo
from typer.testing import CliRunner

from dualarm.cli import app

runner = CliRunner()

UNIT = re.compile(r"\[[^\[\]]+\]")
"""A bracketed word in a help text: "[rad]", "[s]", "[px]" (rich markup would eat it)."""


def _help_texts(callback):
    """The help text of every option and argument of a command, from its annotations."""
    hints = typing.get_type_hints(callback, include_extras=True)
    texts = []
    for hint in hints.values():
        for info in getattr(hint, "__metadata__", ()):
            if isinstance(info, ParameterInfo) and info.help:
                texts.append(info.help)
    return texts


COMMANDS = {
    (info.name or info.callback.__name__).replace("_", "-"): info.callback
    for info in app.registered_commands
}


def test_the_commands_are_found_and_some_help_has_units():
    assert {"plan", "simulate", "models", "reproduce", "render"} <= set(COMMANDS)
    units = {u for cb in COMMANDS.values() for t in _help_texts(cb) for u in UNIT.findall(t)}
    assert {"[rad]", "[s]"} <= units, units


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_help_keeps_every_unit_of_its_option_help_texts(command):
    result = runner.invoke(app, [command, "--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    output = " ".join(result.output.split())  # a help text wrapped over lines, joined again
    for text in _help_texts(COMMANDS[command]):
        for unit in UNIT.findall(text):
            assert unit in output, f"{command} --help lost {unit} of {text!r}"
        words = " ".join(text.split())
        assert words in output, f"{command} --help shows {text!r} altered"


def test_plan_help_keeps_its_units():
    result = runner.invoke(app, ["plan", "--help"], env={"COLUMNS": "200"})
    output = " ".join(result.output.split())
    assert "comma-separated joint values [rad]." in output
    assert "Duration [s]; default the least." in output
