"""``check_track``: measure a flown track against a Plan and judge it; the Report and its outputs."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from ..atomic import write_text_atomic
from ..mission.plan import Plan
from ..progress import ProgressCallback
from .metrics import Metrics, compute_metrics
from .track import Track
from .verdict import FAIL, NOT_MEASURED, Thresholds, Verdict, judge

REPORT_FORMAT = "loiterpath-check-report"
REPORT_VERSION = 1


@dataclass(frozen=True, eq=False)
class Report:
    """The result of a check: measurements, resolved thresholds, one verdict per criterion.

    ``passed`` is True when no criterion failed. ``plan_summary`` carries the plan's numbers the
    report refers to; ``track_source`` names the track.
    """

    metrics: Metrics
    thresholds: Thresholds
    verdicts: tuple[Verdict, ...]
    passed: bool
    plan_summary: dict
    track_source: str

    def verdict(self, name: str) -> Verdict:
        """The verdict of criterion ``name`` (KeyError if there is none)."""
        for v in self.verdicts:
            if v.name == name:
                return v
        raise KeyError(name)

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the failed criteria."""
        return tuple(v.name for v in self.verdicts if v.status == FAIL)

    def to_dict(self) -> dict:
        return {
            "format": REPORT_FORMAT,
            "version": REPORT_VERSION,
            "passed": self.passed,
            "failed": list(self.failed),
            "track": self.track_source,
            "plan": self.plan_summary,
            "verdicts": [v.to_dict() for v in self.verdicts],
            "thresholds": self.thresholds.to_dict(),
            "metrics": self.metrics.to_dict(),
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    def save(self, path: str | os.PathLike) -> Path:
        """Write :meth:`to_json` atomically to ``path``."""
        return write_text_atomic(path, self.to_json() + "\n")

    def summary_text(self) -> str:
        """A few lines for a terminal: the overall result, each criterion, and data problems."""
        m = self.metrics
        tr, lo, dq = m.transit, m.loiter, m.quality
        p = self.plan_summary
        lines = [
            f"check {'PASSED' if self.passed else 'FAILED'}: {self.track_source} against the plan "
            f"({p['word'] or 'no path'}, {p['length_m']:.0f} m, {p['direction']} circle R {p['circle_radius_m']:.1f} m)",
            f"  track: {dq.n_used} samples over {dq.duration_s:.1f} s (every {dq.median_interval_s:.2g} s); "
            f"mission start at t={dq.start_t_s:.1f} s ({dq.start_method})",
        ]
        if tr.n_points:
            lines.append(
                f"  transit: cross-track mean {tr.xtrack_mean_m:.1f} m, RMS {tr.xtrack_rms_m:.1f} m, "
                f"p95 {tr.xtrack_p95_m:.1f} m, max {tr.xtrack_max_m:.1f} m at {tr.worst_time_s:.1f} s "
                f"({tr.worst_lat:.6f}, {tr.worst_lon:.6f}); progress {100 * tr.progress_fraction:.0f} % "
                f"of {tr.planned_length_m:.0f} m, flown {tr.flown_length_m:.0f} m")
        if lo.captured:
            lines.append(
                f"  loiter: captured at {lo.capture_time_s:.1f} s (planned {lo.planned_capture_time_s:.1f} s, "
                f"x{lo.time_ratio:.2f}; path end {lo.expected_time_s:.1f} s)" if lo.time_ratio is not None else
                f"  loiter: captured at {lo.capture_time_s:.1f} s")
        else:
            lines.append("  loiter: NOT captured" + ("" if lo.reached_circle else " (never reached the circle)"))
        if lo.n_points >= 2 and lo.radius_mean_m is not None:
            lines.append(
                f"  circle: flew {lo.direction or '?'} (planned {lo.planned_direction}), radius "
                f"{lo.radius_mean_m:.1f} +- {lo.radius_std_m:.1f} m (planned {lo.planned_radius_m:.1f} m), "
                f"{lo.turns_completed:.2f} turns, altitude error RMS {lo.alt_error_rms_m:.1f} m")
        for v in self.verdicts:
            mark = {FAIL: "FAIL", NOT_MEASURED: " -- "}.get(v.status, " ok ")
            if isinstance(v.value, str) or isinstance(v.limit, str):
                what = f"{v.value or 'n/a'} (wanted {v.limit})"
            else:
                op = ">=" if ">=" in v.rule else "<="
                val = "n/a" if v.value is None else f"{v.value:.3g} {v.unit}"
                what = f"{val} (limit {op} {v.limit:.3g} {v.unit})"
            extra = f": {v.detail}" if v.detail and v.status != "pass" else ""
            lines.append(f"  [{mark}] {v.name:<15} {what}{extra}")
        for prob in dq.problems:
            lines.append(f"  note: {prob}")
        for note in dq.reader_notes:
            lines.append(f"  read: {note}")
        return "\n".join(lines)


def _plan_summary(plan: Plan) -> dict:
    return {
        "origin": [plan.origin_lat, plan.origin_lon],
        "word": plan.path.word,
        "length_m": plan.path.length,
        "turn_radius_m": plan.turn_radius_m,
        "circle_radius_m": plan.circle_radius_m,
        "commanded_radius_m": plan.commanded_radius_m,
        "direction": plan.direction,
        "groundspeed_ms": plan.groundspeed_ms,
        "expected_time_s": plan.expected_time_s,
        "loiter_alt_m": plan.loiter_alt_m,
        "turns": plan.turns,
    }


def check_track(plan: Plan, track: Track, thresholds: Optional[Thresholds] = None,
                progress: Optional[ProgressCallback] = None, start_time_s: Optional[float] = None) -> Report:
    """Measure ``track`` against ``plan`` (a :class:`~loiterpath.mission.plan.Plan`) and judge it.

    ``thresholds``: overrides (None fields take plan-scaled defaults, see
    :mod:`loiterpath.check.verdict`). ``start_time_s``: the mission start on the track's clock
    (default: found from the plan's start point). ``progress(done, total, what)`` is told of each
    stage. Raises :class:`~loiterpath.errors.InputError` for a track with fewer than two usable
    samples.
    """
    limits = (thresholds or Thresholds()).resolve(plan)
    if progress:
        progress(0, 3, "measuring the track")
    metrics = compute_metrics(plan, track, limits, start_time_s=start_time_s)
    if progress:
        progress(2, 3, "judging")
    verdicts = judge(metrics, limits, plan.direction)
    passed = all(v.status != FAIL for v in verdicts)
    if progress:
        progress(3, 3, "checked")
    return Report(metrics, limits, verdicts, passed, _plan_summary(plan), track.source or "track")


def write_report(report: Report, path: str | os.PathLike) -> Path:
    """Write ``report`` as JSON atomically (same as :meth:`Report.save`)."""
    return report.save(path)
