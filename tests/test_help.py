"""Every command's --help has an example, and the command reference (docs/cli.md, with the
README) names every option of every command.  The option list comes from click's own
command objects, so adding an option without documenting it fails here."""
from __future__ import annotations

import re
from pathlib import Path

import click
import pytest

from noisecontact.cli import cli, main

REPO = Path(__file__).resolve().parents[1]
COMMANDS = sorted(cli.commands)


def _help(args, capsys) -> str:
    capsys.readouterr()
    assert main([*args, "--help"]) == 0
    return capsys.readouterr().out


def _options(command: click.Command) -> list[tuple[str, ...]]:
    """Per option of a command its spellings (-o, --output); --help excluded: every command has it."""
    return [tuple(p.opts + p.secondary_opts) for p in command.params
            if isinstance(p, click.Option) and "--help" not in p.opts]


def test_commands_exist():
    # a renamed or removed command must be noticed here (and in docs/cli.md)
    assert set(COMMANDS) >= {"sweep", "info", "collapse", "plot", "landscape", "merge"}


@pytest.mark.parametrize("name", COMMANDS)
def test_every_help_has_an_example(name, capsys):
    text = _help([name], capsys)
    assert re.search(r"^\s*Examples?:\s*$", text, re.M), text
    example_lines = [ln.strip() for ln in text.splitlines() if ln.strip().startswith(f"noisecontact {name}")]
    assert example_lines, f"no 'noisecontact {name} ...' example line in its --help"


def test_top_level_help_lists_whole_descriptions(capsys):
    text = _help([], capsys)
    assert "..." not in text.split("Commands:")[1].split("Examples")[0], text
    for name in COMMANDS:
        short = cli.commands[name].get_short_help_str(limit=10_000)
        assert not short.endswith("..."), (name, short)
        words = " ".join(text.split())  # click wraps the description; compare without line breaks
        assert short in words, (name, short)


@pytest.mark.parametrize("name", COMMANDS)
def test_docs_mention_every_option(name):
    cli_md = (REPO / "docs" / "cli.md").read_text()
    usage = [ln for ln in cli_md.splitlines() if f"noisecontact {name} " in ln]
    assert usage, f"docs/cli.md has no usage line for '{name}'"
    # a usage entry may continue on indented lines (collapse): take the block after its first line
    block = cli_md[cli_md.index(usage[0]):].split("\nnoisecontact ", 1)[0].split("\n```", 1)[0]
    missing = [o[-1] for o in _options(cli.commands[name])
               if not any(re.search(r"(?<![\w-])" + re.escape(x) + r"(?![\w-])", block) for x in o)]
    assert not missing, f"docs/cli.md usage of '{name}' does not list {missing}"
    readme = (REPO / "README.md").read_text()
    assert f"noisecontact {name}" in readme + cli_md


def test_help_and_docs_agree_on_defaults(capsys):
    sweep = " ".join(_help(["sweep"], capsys).split())
    assert "config file's stem" in sweep and "SIGUSR1" in sweep
    landscape = " ".join(_help(["landscape"], capsys).split())
    assert "config file's stem" in landscape
    assert "[--out U.png]" in (REPO / "docs" / "cli.md").read_text()  # optional, as in the code
    assert cli.commands["landscape"].params[1].required is False
    cli_md = " ".join((REPO / "docs" / "cli.md").read_text().split())
    assert "SIGUSR1" in cli_md and "file's* stem" in cli_md


def test_sweep_handles_exactly_the_documented_signals():
    from noisecontact.sweep.run import STOP_SIGNALS

    doc = (REPO / "docs" / "cli.md").read_text()
    for sig in STOP_SIGNALS:
        assert sig.name in doc and sig.name in (cli.commands["sweep"].help or "")
