"""The command line's parser: every option has a help line, and the options, defaults and
choices scripts rely on (DESIGN.md, "Interfaces") are the ones it parses."""

from __future__ import annotations

import argparse

import pytest

from gaitfit.app.cli import build_parser, main

COMMANDS = ("synth", "render", "track", "analyze", "roundtrip", "report", "batch", "stimuli")


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    (act,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(act.choices)


def test_every_subcommand_and_option_has_help():
    parser = build_parser()
    subs = _subparsers(parser)
    assert tuple(subs) == COMMANDS
    for name, sp in subs.items():
        assert sp.description and sp.epilog.startswith("examples:"), name
        for a in sp._actions:
            assert a.help and a.help.strip(), f"gaitfit {name} {a.option_strings or a.dest}"


@pytest.mark.parametrize("name", COMMANDS)
def test_help_lists_every_option_with_text(name, capsys):
    with pytest.raises(SystemExit) as e:
        main([name, "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    sp = _subparsers(build_parser())[name]
    for a in sp._actions:
        for opt in a.option_strings:
            assert opt in out
        # argparse prints the help text after the flag (possibly wrapped)
        assert a.help.split()[0] in out


# (command, argv after the command, expected namespace entries): the documented defaults
PARSED = [
    (
        "synth",
        ["--pattern", "1.10-4.00", "--out", "w.csv"],
        dict(exaggerate=0.0, cycles=3.0, fps=30.0, torso_length=1.0, units=None),
    ),
    (
        "render",
        ["w.csv", "--out", "w.avi"],
        dict(
            traj="w.csv",
            azimuth=45.0,
            elevation=0.0,
            size="640x480",
            noise=0.0,
            dot_sigma=2.0,
            occlusion="none",
            mask=None,
            projection="orthographic",
            seed=0,
        ),
    ),
    ("track", ["v.avi", "--out", "t.csv"], dict(video="v.avi", out="t.csv")),
    (
        "analyze",
        ["a.csv", "b.csv"],
        dict(inputs=["a.csv", "b.csv"], json=None, jsonl=None, plot=None, period=None),
    ),
    (
        "roundtrip",
        ["--pattern", "1.10-4.00"],
        dict(exaggerate=0.0, azimuth=None, noise=0.0, cycles=3.0, seed=0, json=None),
    ),
    ("report", ["a.csv", "--out", "r.html"], dict(input="a.csv", out="r.html")),
    (
        "batch",
        ["d/", "--out", "r.jsonl"],
        dict(inputs=["d/"], out="r.jsonl", resume=False, scheduler=None, workers=None),
    ),
]


@pytest.mark.parametrize(("name", "argv", "expected"), PARSED, ids=[p[0] for p in PARSED])
def test_documented_defaults(name, argv, expected):
    ns = build_parser().parse_args([name, *argv])
    assert ns.command == name
    for k, v in expected.items():
        assert getattr(ns, k) == v, k


@pytest.mark.parametrize(
    "argv",
    [
        ["synth", "--pattern", "1.10-4.00", "--fps", "nan", "--out", "w.csv"],
        ["analyze", "a.csv", "--period", "0"],
        ["render", "w.csv", "--occlusion", "some", "--out", "w.avi"],
        ["synth", "--out", "w.csv"],
    ],
)
def test_usage_errors_follow_the_error_contract(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gaitfit: error:"), err
    assert "--help" in err[0]


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out
