"""The PNG plot draws any report: passed, wrong way, never captured, with a lead-in."""

from __future__ import annotations

import pytest

pytest.importorskip("matplotlib")

from loiterpath.check import check_track  # noqa: E402
from loiterpath.check.plot import plot_report  # noqa: E402
from loiterpath.check.synthetic import ideal_track  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("kind", ["good", "wrong-way", "never", "noisy"])
def test_plot_any_report(tmp_path, plan_ccw, kind):
    tr = {
        "good": lambda: ideal_track(plan_ccw),
        "wrong-way": lambda: ideal_track(plan_ccw, loiter_direction="cw"),
        "never": lambda: ideal_track(plan_ccw).slice_time(0, 20),
        "noisy": lambda: ideal_track(plan_ccw, noise_sigma_m=4.0, with_heading=False),
    }[kind]()
    rep = check_track(plan_ccw, tr)
    p = plot_report(plan_ccw, tr, rep, tmp_path / f"{kind}.png")
    data = p.read_bytes()
    assert data[:8] == PNG and len(data) > 20_000
