"""Every option and argument of every ``icr-opt`` command has help text."""

from __future__ import annotations

import argparse

from icr_opt.cli import build_parser


def _walk(parser: argparse.ArgumentParser, path: str):
    """``(command path, action)`` for every action of the parser and of its sub-commands."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _walk(sub, f"{path} {name}")
        else:
            yield path, action


def test_every_option_has_help() -> None:
    missing = []
    commands = set()
    for path, action in _walk(build_parser(), "icr-opt"):
        commands.add(path)
        if action.help == argparse.SUPPRESS:
            continue
        if not (action.help or "").strip():
            missing.append(f"{path} {'/'.join(action.option_strings) or action.dest}")
    assert not missing, "options without help: " + ", ".join(missing)
    # the walk reached the sub-commands, including the ones the issue names
    assert {"icr-opt regions", "icr-opt render", "icr-opt demo"} <= commands


def test_named_options_have_help() -> None:
    """The options that once had none: --normals, --patch-metric, --center-wrench, render's
    --png/--ply/--glb and demo --quiet."""
    helps = {}
    for path, action in _walk(build_parser(), "icr-opt"):
        for opt in action.option_strings:
            helps[f"{path} {opt}"] = action.help or ""
    for key in (
        "icr-opt regions --normals",
        "icr-opt regions --patch-metric",
        "icr-opt regions --center-wrench",
        "icr-opt quality --normals",
        "icr-opt render --png",
        "icr-opt render --ply",
        "icr-opt render --glb",
        "icr-opt demo --quiet",
    ):
        assert len(helps[key].split()) >= 3, key
    assert "docs/conventions.md" in helps["icr-opt regions --conventions"]
