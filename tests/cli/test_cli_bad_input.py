"""Every command's bad input: exit 2, ONE line naming what is wrong, no traceback, no output file.

One table walks the commands (connection strings, numbers, files, every field of ``.plan``,
``.waypoints`` and plan ``.json`` mission items); each row is (id, argv, what the line must
contain). ``{wpl}``, ``{qgc}``, ``{json}`` are valid files from ``loiterpath plan``; ``{bad}`` is
the row's broken copy of one of them; ``{d}`` the row's folder. Nothing in ``{d}`` may change.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Optional

import pytest

import loiterpath.cli.sim as sim_cli
from loiterpath.cli import main

PLAN = ["plan", "--from", "-35.3550,149.1500,100", "--heading", "90", "--airspeed", "22", "--bank-limit", "65",
        "--sensor", "-35.363262,149.175237", "--radius", "120", "--alt", "120", "--home",
        "-35.363262,149.165237,584"]
TOUR = ["tour", "--from", "-35.3632,149.1652,120", "--heading", "250", "--airspeed", "22", "--bank-limit", "45",
        "--home", "-35.363262,149.165237,584", "--sensors", "{d}/s.csv", "-o", "{d}/t.plan"]
SENSORS = "lat,lon,radius_m,turns,direction,alt_m\n-35.352,149.178,150,2,ccw,100\n-35.360,149.190,150,1,either,120\n"
FLY = ["fly", "--sensor", "-35.35,149.18", "--radius", "150", "--alt", "100", "--timeout", "0.5"]
LINK_OK = ["--connect", "udpin:127.0.0.1:0", "--timeout", "0.5"]


# ----------------------------------------------------------------------------- broken files
def qgc_item(key, value, index: int = 0) -> Callable[[dict], None]:
    """Set mission.items[index][key] (``key`` may be ("params", k)) of a .plan document."""
    def edit(doc: dict) -> None:
        item = doc["mission"]["items"][index]
        if isinstance(key, tuple):
            item[key[0]][key[1]] = value
        elif value is KeyError:
            del item[key]
        else:
            item[key] = value
    return edit


def qgc_home(k: Optional[int], value) -> Callable[[dict], None]:
    def edit(doc: dict) -> None:
        if k is None:
            doc["mission"]["plannedHomePosition"] = value
        else:
            doc["mission"]["plannedHomePosition"][k] = value
    return edit


def json_item(key, value, index: int = 1) -> Callable[[dict], None]:
    """Set mission.items[index][key] of a plan .json document."""
    def edit(doc: dict) -> None:
        item = doc["mission"]["items"][index]
        if isinstance(key, tuple):
            item[key[0]][key[1]] = value
        else:
            item[key] = value
    return edit


def wpl_field(column: int, text: str, line: int = 3) -> Callable[[list], None]:
    """Replace one tab-separated field on ``line`` (1-based; line 1 is the header)."""
    def edit(lines: list) -> None:
        fields = lines[line - 1].split("\t")
        fields[column] = text
        lines[line - 1] = "\t".join(fields)
    return edit


def wpl_line(line: int, text: str) -> Callable[[list], None]:
    def edit(lines: list) -> None:
        lines[line - 1] = text
    return edit


def _qgc_cases():
    c = [(f"command={v!r}", qgc_item("command", v), f"mission.items[0].command: got {v!r}, must be a whole number 0..65535")
         for v in (None, "16", 70000, -1, 16.5, True)]
    c += [
        ("frame=null", qgc_item("frame", None), "mission.items[0].frame: got None"),
        ("frame=256", qgc_item("frame", 256), "mission.items[0].frame: got 256"),
        ("frame='3'", qgc_item("frame", "3"), "mission.items[0].frame"),
        ("param1='x'", qgc_item(("params", 0), "x"), "mission.items[0].params[0]: got 'x'"),
        ("param1=true", qgc_item(("params", 0), True), "mission.items[0].params[0]"),
        ("param1=1e39", qgc_item(("params", 0), 1e39), "float32"),
        ("param4=[1]", qgc_item(("params", 3), [1]), "mission.items[0].params[3]"),
        ("lat=null", qgc_item(("params", 4), None), "params[4] (latitude): got NaN"),
        ("lat=91", qgc_item(("params", 4), 91.0), "params[4] (latitude): got 91.0, must be -90..90"),
        ("lat='x'", qgc_item(("params", 4), "x"), "params[4] (latitude): got 'x'"),
        ("lon=null", qgc_item(("params", 5), None), "params[5] (longitude)"),
        ("lon=181", qgc_item(("params", 5), 181.0), "must be -180..180"),
        ("alt=null", qgc_item(("params", 6), None), "params[6] (altitude)"),
        ("alt=1e39", qgc_item(("params", 6), 1e39), "params[6] (altitude)"),
        ("params of 6", qgc_item("params", [0, 0, 0, 0, 1, 2]), "list of 7"),
        ("params=null", qgc_item("params", None), "list of 7"),
        ("autoContinue='yes'", qgc_item("autoContinue", "yes"), "autoContinue: got 'yes'"),
        ("no command", qgc_item("command", KeyError), 'missing "command"'),
        ("ComplexItem", qgc_item("type", "ComplexItem"), "not supported"),
        ("home lat=null", qgc_home(0, None), "plannedHomePosition[0] (latitude)"),
        ("home alt='x'", qgc_home(2, "x"), "plannedHomePosition[2] (altitude): got 'x'"),
        ("home of 2", qgc_home(None, [1.0, 2.0]), "plannedHomePosition must be"),
    ]
    return c


def _wpl_cases():
    return [
        ("seq=x", wpl_field(0, "x"), "line 3 (seq): got 'x'"),
        ("current=2", wpl_field(1, "2"), "line 3 (current): got 2"),
        ("frame=256", wpl_field(2, "256"), "line 3 (frame): got 256"),
        ("frame=x", wpl_field(2, "x"), "line 3 (frame)"),
        ("command=70000", wpl_field(3, "70000"), "line 3 (command): got 70000, must be a whole number 0..65535"),
        ("command=-1", wpl_field(3, "-1"), "line 3 (command)"),
        ("command=16.5", wpl_field(3, "16.5"), "line 3 (command): got '16.5'"),
        ("param1=x", wpl_field(4, "x"), "line 3 (param1): got 'x', must be a number"),
        ("param2=1e39", wpl_field(5, "1e39"), "line 3 (param2)"),
        ("lat=nan", wpl_field(8, "nan"), "line 3 (latitude): got NaN"),
        ("lat=91", wpl_field(8, "91.000000"), "line 3 (latitude): got 91.0"),
        ("lat=x", wpl_field(8, "x"), "line 3 (latitude)"),
        ("lon=nan", wpl_field(9, "nan"), "line 3 (longitude)"),
        ("lon=-181", wpl_field(9, "-181.0"), "line 3 (longitude): got -181.0"),
        ("alt=nan", wpl_field(10, "nan"), "line 3 (altitude)"),
        ("alt=inf", wpl_field(10, "inf"), "line 3 (altitude)"),
        ("autocontinue=2", wpl_field(11, "2"), "line 3 (autocontinue)"),
        ("11 fields", wpl_line(3, "1\t0\t3\t16\t0\t0\t0\t0\t-35.3\t149.1\t100"), "line 3: 11 fields"),
        ("bad header", wpl_line(1, "QGC WPL 999"), "not a valid QGC WPL"),
        ("home lat=nan", wpl_field(8, "nan", line=2), "line 2 (latitude)"),
    ]


def _json_cases():
    return [
        ("json command=70000", json_item("command", 70000), "item 1 command: got 70000"),
        ("json frame=-1", json_item("frame", -1), "item 1 frame"),
        ("json lat=91", json_item("lat_deg", 91.0), "item 1 latitude: got 91.0"),
        ("json lat=null", json_item("lat_deg", None), "malformed"),
        ("json param1='x'", json_item(("params", 0), "x"), "malformed"),
    ]


# ----------------------------------------------------------------------------- the table
def _link_rows(command: str, head: list, tail: list):
    """Connection-string rows for one command (argv = head + [--connect, X] + tail)."""
    rows = []
    for url, want in (
        ("bogus:foo", "bogus:foo: unknown connection kind 'bogus'"),
        ("udpout:127.0.0.1", "udpout:127.0.0.1: no port"),
        ("udpout:127.0.0.1:99999", "port 99999 out of range 1..65535"),
        ("udpout:127.0.0.1:0", "port 0 out of range 1..65535"),
        ("tcp:127.0.0.1:abc", "port 'abc' is not a number"),
        ("udpin:127.0.0.1:-1", "port '-1'"),
        ("tcp::5760", "no host"),
        ("127.0.0.1:14550", "say which way"),
        ("UDPIN:127.0.0.1:14550", "lower case"),
        ("/dev/ttyNOPE", "/dev/ttyNOPE: no such serial device"),
        ("/dev/ttyNOPE,abc", "baud rate 'abc'"),
        ("{d}", "is a folder, not a serial device"),
        ("udpin:192.0.2.1:14550", "192.0.2.1 is not an address of this machine"),
        ("", "connection string is empty"),
    ):
        rows.append((f"{command} --connect {url or 'EMPTY'}", head + ["--connect", url] + tail, want))
    return rows


ROWS = [
    # demo
    ("demo --turns 0", ["demo", "--turns", "0", "--out", "{d}/demo"], "--turns must be 1..255"),
    ("demo --speedup 0", ["demo", "--speedup", "0", "--out", "{d}/demo"], "--speedup"),
    ("demo --speedup nan", ["demo", "--speedup", "nan", "--out", "{d}/demo"], "--speedup"),
    ("demo --out file", ["demo", "--out", "{wpl}"], "not a folder"),
    ("demo --direction up", ["demo", "--direction", "up"], "invalid choice: 'up'"),
    # solve
    ("solve --start 0", ["solve", "--start", "0", "--heading", "0", "--center", "0,0", "--radius", "1",
                         "--turn-radius", "1"], "--start must be X,Y"),
    ("solve --center nan", ["solve", "--start", "-1,-2", "--heading", "0", "--center", "0,nan", "--radius", "1",
                            "--turn-radius", "1"], "--center must be finite"),
    ("solve --radius 0", ["solve", "--start", "-1,-2", "--heading", "-90", "--center", "0,0", "--radius", "0",
                          "--turn-radius", "1"], "--radius must be > 0"),
    ("solve --turn-radius -1", ["solve", "--start", "-1,-2", "--heading", "0", "--center", "0,0", "--radius", "1",
                                "--turn-radius", "-1"], "--turn-radius must be > 0"),
    ("solve --heading x", ["solve", "--start", "-1,-2", "--heading", "x", "--center", "0,0", "--radius", "1",
                           "--turn-radius", "1"], "--heading must be a number"),
    # plan
    ("plan --from 2 values", ["plan", "--from", "-35.3,149.1"] + PLAN[3:] + ["-o", "{d}/o.plan"], "--from"),
    ("plan --sensor lon 249", PLAN[:10] + ["-35.36,249.17"] + PLAN[11:] + ["-o", "{d}/o.plan"], "--sensor"),
    ("plan --sensor lat -95", PLAN[:10] + ["-95,149.17"] + PLAN[11:] + ["-o", "{d}/o.plan"], "--sensor"),
    ("plan --home 2 values", PLAN[:-1] + ["-35.36,149.16", "-o", "{d}/o.plan"], "--home"),
    ("plan --radius -5", PLAN[:12] + ["-5"] + PLAN[13:] + ["-o", "{d}/o.plan"], "--radius"),
    ("plan --alt nan", PLAN[:14] + ["nan"] + PLAN[15:] + ["-o", "{d}/o.plan"], "--alt"),
    ("plan -o .txt", PLAN + ["-o", "{d}/o.waypoints", "-o", "{d}/o.txt"], "o.txt: unknown output format (.txt)"),
    ("plan -o no folder", PLAN + ["-o", "{d}/nope/o.plan"], "does not exist"),
    ("plan --loiter-model missing", PLAN + ["--loiter-model", "{d}/nope.json", "-o", "{d}/o.plan"], "nope.json"),
    # upload: files (read before any connection)
    ("upload missing file", ["upload", "{d}/nope.waypoints"] + LINK_OK, "cannot read"),
    ("upload .txt", ["upload", "{d}/m.txt"] + LINK_OK, "unknown mission file format (.txt); use .waypoints, .plan, .json"),
    ("upload .geojson", ["upload", "{d}/m.geojson"] + LINK_OK, "holds no mission"),
    ("upload --retries x", ["upload", "{wpl}", "--retries", "x"] + LINK_OK, "--retries: invalid int value"),
    ("upload --baud 0", ["upload", "{wpl}", "--baud", "0"] + LINK_OK, "--baud must be a positive"),
    ("upload --signing-key ''", ["upload", "{wpl}", "--signing-key", ""] + LINK_OK, "--signing-key is empty"),
    ("download --signing-key ''", ["download", "-o", "{d}/o.plan", "--signing-key", ""] + LINK_OK,
     "--signing-key is empty"),
    ("fly --signing-key ''", FLY + ["--signing-key", ""] + LINK_OK[:2], "--signing-key is empty"),
    ("upload --timeout 0", ["upload", "{wpl}", "--connect", "udpin:127.0.0.1:0", "--timeout", "0"], "--timeout"),
    ("upload --timeout nan", ["upload", "{wpl}", "--connect", "udpin:127.0.0.1:0", "--timeout", "nan"], "--timeout"),
    # download
    ("download -o .txt", ["download", "-o", "{d}/out.txt"] + LINK_OK,
     "out.txt: unknown mission file format (.txt); a mission is written as .waypoints or .plan"),
    ("download -o .geojson", ["download", "-o", "{d}/out.geojson"] + LINK_OK, "written as .waypoints or .plan"),
    ("download -o .json", ["download", "-o", "{d}/out.json"] + LINK_OK, "written as .waypoints or .plan"),
    ("download -o no folder", ["download", "-o", "{d}/nope/out.plan"] + LINK_OK, "does not exist"),
    ("download --baud -3", ["download", "-o", "{d}/out.plan", "--baud", "-3"] + LINK_OK, "--baud"),
    # fly
    ("fly --sensor lat -95", ["fly", "--sensor", "-95,149.18"] + FLY[3:] + LINK_OK[:2], "--sensor"),
    ("fly --sensor 1 value", ["fly", "--sensor", "-35.3"] + FLY[3:] + LINK_OK[:2], "--sensor"),
    ("fly --radius 0", FLY[:4] + ["0"] + FLY[5:] + LINK_OK[:2], "--radius must be > 0"),
    ("fly --alt nan", FLY[:6] + ["nan"] + FLY[7:] + LINK_OK[:2], "--alt must be a finite"),
    ("fly --wind 1 value", FLY + ["--wind", "-3"] + LINK_OK[:2], "--wind must be E,N"),
    ("fly --turns -1", FLY + ["--turns", "-1"] + LINK_OK[:2], "--turns must be >= 0"),
    ("fly --out file", FLY + ["--out", "{wpl}"] + LINK_OK[:2], "not a folder"),
    ("fly --turn-radius -5", FLY + ["--turn-radius", "-5"] + LINK_OK[:2], "--turn-radius must be > 0 m"),
    ("fly --capture-timeout -1", FLY + ["--capture-timeout", "-1"] + LINK_OK[:2], "--capture-timeout must be > 0 s"),
    ("fly --latency -1", FLY + ["--latency", "-1"] + LINK_OK[:2], "--latency must be >= 0 s"),
    ("fly --latency nan", FLY + ["--latency", "nan"] + LINK_OK[:2], "--latency"),
    ("fly bad --connect, --out", FLY + ["--out", "{d}/flight", "--connect", "bogus:foo"], "bogus:foo"),
    ("fly neither --sensor nor --sensors", ["fly", "--alt", "100"] + LINK_OK, "missing --sensor, --radius"),
    ("fly --sensor without --radius", ["fly", "--sensor", "-35.35,149.18", "--alt", "100"] + LINK_OK, "--radius"),
    ("fly --sensors and --sensor", ["fly", "--sensors", "{d}/s.csv"] + FLY[1:5] + LINK_OK, "not both"),
    ("fly --sensors missing file", ["fly", "--sensors", "{d}/nope.csv"] + LINK_OK, "nope.csv"),
    ("fly --sensors --return-radius 0", ["fly", "--sensors", "{d}/nope.csv", "--end", "return",
                                         "--return-radius", "0"] + LINK_OK, "nope.csv"),
    # sim (never reaches serving: time.sleep raises in the test)
    ("sim --home 2 values", ["sim", "--home", "-35.36,149.16"], "--home"),
    ("sim --home lat -95", ["sim", "--home", "-95,149.16,584"], "latitude -90..90"),
    ("sim --home nan", ["sim", "--home", "-35,149,nan"], "--home"),
    ("sim --airborne 3 values", ["sim", "--airborne", "-35.36,149.16,100"], "--airborne"),
    ("sim --listen bogus:foo", ["sim", "--listen", "bogus:foo"], "bogus:foo"),
    ("sim --listen other host", ["sim", "--listen", "udpin:192.0.2.1:14550"], "loopback"),
    ("sim --speedup 0", ["sim", "--speedup", "0"], "--speedup"),
    ("sim --param", ["sim", "--param", "NOEQUALS"], "--param must look like NAME=VALUE"),
    ("sim --gust nan", ["sim", "--gust", "nan"], "--gust"),
    ("sim --gust -1", ["sim", "--gust", "-1"], "--gust"),
    ("sim --gps-noise -1", ["sim", "--gps-noise", "-1"], "--gps-noise"),
    ("sim --gps-noise inf", ["sim", "--gps-noise", "inf"], "--gps-noise"),
    ("sim --seed -1", ["sim", "--seed", "-1"], "--seed"),
    ("sim --param X=nan", ["sim", "--param", "X=nan"], "--param"),
    # check
    ("check --plan missing", ["check", "--plan", "{d}/nope.json", "--track", "{d}/t.tlog"], "nope.json"),
    ("check --plan .waypoints", ["check", "--plan", "{wpl}", "--track", "{d}/t.tlog"], "read from its .json file"),
    ("check --plan bad item", ["check", "--plan", "{bad}", "--track", "{d}/t.tlog"], "item 1 command"),
    ("check --transit-rms x", ["check", "--plan", "{json}", "--track", "{d}/t.tlog", "--transit-rms", "x"],
     "--transit-rms: invalid float value"),
    ("check --track missing", ["check", "--plan", "{json}", "--track", "{d}/nope.tlog", "-o", "{d}/r.json"],
     "nope.tlog"),
    # tour
    ("tour --return-to lon 200", TOUR + ["--end", "return", "--return-to", "-35.36,200"], "--return-to: longitude"),
    ("tour --return-radius -5", TOUR + ["--end", "return", "--return-radius", "-5"], "--return-radius must be > 0"),
    ("tour --return-radius nan", TOUR + ["--end", "return", "--return-radius", "nan"], "--return-radius"),
    ("tour --alt nan", TOUR + ["--alt", "nan"], "--alt must be finite"),
    ("tour --heading nan", TOUR[:3] + ["--heading", "nan"] + TOUR[5:], "--heading must be finite"),
    ("tour --from lat -95", ["tour", "--from", "-95,149.1,120"] + TOUR[3:], "latitude must be within -90..90"),
    ("tour -o .txt", TOUR + ["-o", "{d}/t.txt"], "t.txt: unknown output format"),
    ("tour --sensors missing", TOUR[:-4] + ["--sensors", "{d}/nope.csv", "-o", "{d}/t.plan"], "nope.csv"),
    ("tour --sensors null lat", TOUR[:-4] + ["--sensors", "{d}/s_bad.csv", "-o", "{d}/t.plan"], "s_bad.csv:2: lat"),
    # calibrate
    ("calibrate nothing", ["calibrate", "-o", "{d}/m.json"], "give --track FILE"),
    ("calibrate --plan bad item", ["calibrate", "--plan", "{bad}", "--track", "{d}/t.tlog", "-o", "{d}/m.json"],
     "item 1 command"),
    ("calibrate --duration 0", ["calibrate", "--connect", "udpin:127.0.0.1:0", "--duration", "0", "-o", "{d}/m.json"],
     "--duration"),
]
ROWS += _link_rows("upload", ["upload", "{wpl}"], ["--timeout", "0.5"])
ROWS += _link_rows("download", ["download", "-o", "{d}/out.waypoints"], ["--timeout", "0.5"])
ROWS += _link_rows("fly", FLY, [])
ROWS += [r for r in _link_rows("calibrate", ["calibrate"], ["--duration", "1", "-o", "{d}/m.json"])]
ROWS += [(f"upload .plan {i}", ["upload", "{bad}"] + LINK_OK, want) for i, _, want in _qgc_cases()]
ROWS += [(f"upload .waypoints {i}", ["upload", "{bad}"] + LINK_OK, want) for i, _, want in _wpl_cases()]
ROWS += [(f"upload .json {i}", ["upload", "{bad}"] + LINK_OK, want) for i, _, want in _json_cases()]

# the file edit of each row that uses {bad}: (source kind, edit)
EDITS = {f"upload .plan {i}": ("qgc", e) for i, e, _ in _qgc_cases()}
EDITS |= {f"upload .waypoints {i}": ("wpl", e) for i, e, _ in _wpl_cases()}
EDITS |= {f"upload .json {i}": ("json", e) for i, e, _ in _json_cases()}
EDITS["check --plan bad item"] = EDITS["calibrate --plan bad item"] = ("json", json_item("command", 70000))


@pytest.fixture(scope="module")
def good_files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("good")
    files = {"wpl": d / "mission.waypoints", "qgc": d / "mission.plan", "json": d / "plan.json"}
    assert main(PLAN + sum((["-o", str(p)] for p in files.values()), [])) == 0
    return files


def _broken(kind: str, edit, good: dict[str, Path], d: Path) -> Path:
    src = good[kind]
    out = d / f"bad{src.suffix}"
    if kind == "wpl":
        lines = src.read_text().splitlines()
        edit(lines)
        out.write_text("\n".join(lines) + "\n")
    else:
        doc = json.loads(src.read_text())
        edit(doc)
        out.write_text(json.dumps(doc))
    return out


def _run(argv: list) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's own errors
        return int(exc.code)


def _as_param(row):
    if not hasattr(row, "marks"):  # a plain (id, argv, want) row; pytest.param rows carry marks
        return pytest.param(*row[1:], id=row[0])
    return pytest.param(*row.values[1:], id=row.values[0], marks=row.marks)


@pytest.mark.parametrize("argv,want", [_as_param(r) for r in ROWS])
def test_bad_input_is_one_line_and_exit_2(argv, want, request, good_files, tmp_path, capsys, monkeypatch):
    def never_serve(_s):
        raise AssertionError("the simulator started serving: the input was accepted")

    monkeypatch.setattr(sim_cli.time, "sleep", never_serve)
    row_id = request.node.callspec.id
    (tmp_path / "t.tlog").write_bytes(b"")
    (tmp_path / "m.txt").write_text("not a mission\n")
    (tmp_path / "m.geojson").write_text("{}\n")
    (tmp_path / "s.csv").write_text(SENSORS)
    (tmp_path / "s_bad.csv").write_text(SENSORS.replace("-35.352,", ",", 1))
    subs = {"{d}": str(tmp_path), **{f"{{{k}}}": str(v) for k, v in good_files.items()}}
    if row_id in EDITS:
        subs["{bad}"] = str(_broken(*EDITS[row_id], good_files, tmp_path))
    before = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*")}
    good_before = {p: p.read_bytes() for p in good_files.values()}
    args = []
    for a in argv:
        for k, v in subs.items():
            a = a.replace(k, v)
        args.append(a)

    rc = _run(args)
    cap = capsys.readouterr()
    err = cap.err.strip()
    assert rc == 2, f"exit {rc}: {cap.err}{cap.out}"
    assert "Traceback" not in cap.err
    assert len(err.splitlines()) == 1, f"not one line:\n{cap.err}"
    assert want in err, err
    assert err.startswith(f"loiterpath {args[0]}: error: "), err
    after = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*")}
    assert after == before, f"files changed: {set(after) ^ set(before)}"
    assert {p: p.read_bytes() for p in good_files.values()} == good_before


def test_valid_copies_are_accepted(good_files, tmp_path):
    # the broken files differ from good ones only by their edit: an unedited copy reads
    from loiterpath.files import read_mission

    for kind in ("qgc", "wpl", "json"):
        assert read_mission(_broken(kind, lambda _doc: None, good_files, tmp_path)).items


def test_every_command_has_rows():
    from loiterpath.cli import COMMANDS

    assert {(r.values if hasattr(r, "marks") else r)[1][0] for r in ROWS} == set(COMMANDS)
