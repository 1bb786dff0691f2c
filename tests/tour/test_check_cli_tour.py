"""`loiterpath check --plan tour.json`: the command checks a tour (every loiter in order), not only
a single-sensor plan (issue 16: "the checker learns tours"; the command did not read them)."""

from __future__ import annotations

import numpy as np
import pytest

from loiterpath.check import Track
from loiterpath.cli import main
from loiterpath.tour.export import write_tour


def _flown_csv(tour, path, *, backwards=False):
    from loiterpath.sim.vehicle import SimVehicle
    from test_tour_flight import HOME

    v = SimVehicle(*HOME, airborne=(tour.start[0], tour.start[1], tour.start[2], tour.start[3]))
    v.load_mission(list(tour.mission.items))
    v.set_mode(10)
    track = Track.from_states(v.run(tour.time_s * 1.2 + 120.0, 0.2), source="sim")
    rows = np.column_stack([track.t_s, track.lat, track.lon, track.alt_m])
    np.savetxt(path, rows, delimiter=",", header="t_s,lat,lon,alt_m", comments="", fmt="%.8f")
    return path


def test_check_command_reads_a_tour(tmp_path, capsys):
    from test_tour_flight import _tour

    tour = _tour()
    plan = write_tour(tour, tmp_path / "tour.json")[0]
    track = _flown_csv(tour, tmp_path / "flight.csv")
    rc = main(["check", "--plan", str(plan), "--track", str(track), "-o", str(tmp_path / "r.json"),
               "--plot", str(tmp_path / "r.png")])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "PASS" in out.upper()
    assert (tmp_path / "r.json").exists() and (tmp_path / "r.png").exists()
    # single-sensor thresholds make no sense for a tour: bad input, named
    assert main(["check", "--plan", str(plan), "--track", str(track), "--transit-rms", "5"]) == 2
    assert "--transit-rms" in capsys.readouterr().err
