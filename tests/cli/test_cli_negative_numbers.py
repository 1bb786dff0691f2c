"""Negative numbers after every option that takes coordinates, in every command (issue 15).

argparse alone reads ``--home -35.36,149.16,584`` as a missing value followed by an unknown option
("--home: expected one argument"); only plain negatives such as ``-35`` were accepted.
"""

from __future__ import annotations

import argparse

import pytest

from loiterpath.cli import build_parser, main


def _subparsers(optional: bool = False) -> dict[str, argparse.ArgumentParser]:
    """The sub-command parsers (a fresh set); ``optional``: with no option required, so that one
    option can be parsed on its own."""
    parser = build_parser()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            subs = dict(action.choices)
            if optional:
                for sub in subs.values():
                    for a in sub._actions:
                        a.required = False
            return subs
    raise AssertionError("no sub-commands")


def _coordinate_options():
    """(command, option, dest, n values) for every option whose metavar is a comma-separated tuple."""
    out = []
    for name, sub in _subparsers().items():
        for action in sub._actions:
            mv = action.metavar if isinstance(action.metavar, str) else ""
            if action.option_strings and "," in mv:
                out.append((name, action.option_strings[0], action.dest, mv.count(",") + 1))
    return out


COORDINATE_OPTIONS = _coordinate_options()


def test_the_walk_finds_the_known_coordinate_options():
    found = {(c, o) for c, o, _, _ in COORDINATE_OPTIONS}
    assert {("plan", "--from"), ("plan", "--sensor"), ("plan", "--home"), ("solve", "--start"),
            ("solve", "--center"), ("fly", "--sensor"), ("fly", "--wind"), ("sim", "--home"),
            ("sim", "--airborne"), ("calibrate", "--centre")} <= found


@pytest.mark.parametrize("command,option,dest,n", COORDINATE_OPTIONS,
                         ids=[f"{c} {o}" for c, o, _, _ in COORDINATE_OPTIONS])
@pytest.mark.parametrize("form", ["separate", "equals"])
def test_negative_values_are_values(command, option, dest, n, form):
    value = ",".join(["-35.5", "-149.25", "-584", "-90"][:n])
    sub = _subparsers(optional=True)[command]
    args, rest = sub.parse_known_args([option, value] if form == "separate" else [f"{option}={value}"])
    got = getattr(args, dest)
    assert rest == [], rest
    if isinstance(got, tuple):
        assert got == tuple(float(v) for v in value.split(","))
    else:
        assert got == value


@pytest.mark.parametrize("value", ["-.5,3", "-1e3,-2E-2"])
def test_exponent_and_leading_dot_forms(value):
    args, rest = _subparsers(optional=True)["solve"].parse_known_args(["--start", value])
    assert rest == [] and args.start == value


def test_unknown_options_are_still_options(capsys):
    # the wider negative-number rule must not swallow real option names
    with pytest.raises(SystemExit) as exc:
        main(["solve", "--start", "0,0", "--heading", "-90", "--center", "-500,-20", "--radius", "100",
              "--turn-radius", "50", "--bogus", "1"])
    assert exc.value.code == 2
    assert "--bogus" in capsys.readouterr().err


def test_readme_sim_example_parses():
    # the README's own example (issue 15: exited 2 with "--home: expected one argument")
    args = build_parser().parse_args(["sim", "--listen", "udpin:127.0.0.1:14550", "--home",
                                      "-35.363262,149.165237,584", "--speedup", "20"])
    assert args.home == "-35.363262,149.165237,584" and args.speedup == 20.0


def test_readme_sim_example_runs_with_a_negative_home(monkeypatch, capsys):
    # the whole command up to serving: the simulator starts at the negative home, then is stopped
    import loiterpath.cli.sim as sim_cli

    seen = {}

    def stop(_s):
        raise KeyboardInterrupt

    import loiterpath.sim as sim_pkg

    real = sim_pkg.start_simulator

    def spy(**kw):
        seen.update(kw)
        kw["listen"] = ["udpin:127.0.0.1:0"]
        return real(**kw)

    monkeypatch.setattr(sim_pkg, "start_simulator", spy)
    monkeypatch.setattr(sim_cli.time, "sleep", stop)
    rc = main(["sim", "--listen", "udpin:127.0.0.1:14550", "--home", "-35.363262,149.165237,584",
               "--speedup", "20", "--airborne", "-35.36,149.16,100,-90", "--quiet"])
    assert rc == 0, capsys.readouterr().err
    assert seen["home"] == (-35.363262, 149.165237, 584.0)
    assert seen["airborne"] == (-35.36, 149.16, 100.0, -90.0)


def test_plain_negative_numbers_still_work():
    args = build_parser().parse_args(["plan", "--from", "-35.3,149.1,100", "--heading", "-90",
                                      "--sensor", "-35.35,149.17", "--radius", "150", "--alt", "100",
                                      "--turn-radius", "60", "-o", "x.waypoints", "--wind-from", "-10",
                                      "--wind-speed", "3"])
    assert args.heading == -90.0 and args.wind_from == -10.0 and args.start == (-35.3, 149.1, 100.0)
