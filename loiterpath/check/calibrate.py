"""Fit the loiter model (flown radius against commanded radius) from flown loiters.

A flight (or several) loitered about a known centre at one, two or three commanded radii. The
steady loiters are found in the track without timing information: samples whose distance from the
centre stays steady (rolling standard deviation below max(2 m, 2 %) over a window of about a third
of a turn of the smallest commanded radius, the windowed radius drifting less than 0.15 m/s) while
circling, for at least one full turn. Steady stretches of about the same radius (within
max(3 m, 4 %)) are one loiter; loiters are matched to the commanded radii in order of size
(the flown radius grows with the commanded one). Each gives a :class:`LoiterSample`; with two or more
distinct commanded radii ``flown = scale(alt) * gain * commanded + offset`` is fitted by least
squares (scale = EAS2TAS^2 at the loiter altitude AMSL, as
:class:`~loiterpath.mission.loiter_model.LoiterModel`), with one radius only the offset is fitted
and the gain kept from the prior model.

Frames: a local frame on each centre (x east, y north, metres); altitudes metres AMSL unless named
otherwise; radii metres.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Optional, Sequence

import numpy as np

from ..atomic import write_text_atomic
from ..errors import InputError, OperationError
from ..geo import LocalFrame
from .track import FlightLog, Track

if TYPE_CHECKING:  # pragma: no cover
    from ..mission.loiter_model import LoiterModel
    from ..mission.plan import Plan

CENTRE_MERGE_M = 5.0
#: Largest radial drift (m/s, over one window) of a steady loiter.
MAX_DRIFT_MS = 0.15


@dataclass(frozen=True)
class LoiterSample:
    """One steady loiter: |commanded| and mean flown radius (m), its spread, altitude and speed."""

    commanded_m: float
    flown_m: float
    spread_m: float
    alt_amsl_m: float
    groundspeed_ms: Optional[float]
    turns: float
    direction: str
    t_start_s: float
    t_end_s: float
    centre_lat: float
    centre_lon: float

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class LoiterTarget:
    """Where and at which |radius| (m) the vehicle was commanded to loiter."""

    centre_lat: float
    centre_lon: float
    commanded_m: tuple[float, ...]
    source: str


@dataclass(frozen=True)
class Calibration:
    """A fitted model, the loiters it came from and advice for a plan.

    ``residuals_m``: fitted minus measured flown radius per sample. When a plan is given:
    ``planned_circle_m`` (the circle the plan expected), ``flown_for_plan_m`` (what was flown at the
    plan's commanded radius, if it was among the samples), and ``command_for_plan_m`` (what to
    command so that the fitted model flies the planned circle; ``command_for_plan_stored_m`` the
    value the autopilot can store).
    """

    model: "LoiterModel"
    samples: tuple[LoiterSample, ...]
    residuals_m: tuple[float, ...]
    method: str
    notes: tuple[str, ...] = ()
    planned_circle_m: Optional[float] = None
    plan_commanded_m: Optional[float] = None
    flown_for_plan_m: Optional[float] = None
    command_for_plan_m: Optional[float] = None
    command_for_plan_stored_m: Optional[float] = None

    def to_dict(self) -> dict:
        d = {
            "model": self.model.to_dict(),
            "method": self.method,
            "samples": [s.to_dict() for s in self.samples],
            "residuals_m": list(self.residuals_m),
            "notes": list(self.notes),
            "plan": None,
        }
        if self.planned_circle_m is not None:
            d["plan"] = {
                "planned_circle_m": self.planned_circle_m, "commanded_m": self.plan_commanded_m,
                "flown_m": self.flown_for_plan_m,
                "flown_minus_planned_m": (self.flown_for_plan_m - self.planned_circle_m)
                if self.flown_for_plan_m is not None else None,
                "command_instead_m": self.command_for_plan_m, "command_instead_stored_m": self.command_for_plan_stored_m,
            }
        return d

    def summary_text(self) -> str:
        m = self.model
        lines = [f"loiter model: flown = {'EAS2TAS^2 * ' if m.use_eas2tas else ''}{m.gain:.4f} * commanded "
                 f"+ {m.offset_m:.2f} m  ({self.method})"]
        for s, res in zip(self.samples, self.residuals_m):
            lines.append(f"  commanded {s.commanded_m:.0f} m -> flown {s.flown_m:.1f} +- {s.spread_m:.1f} m "
                         f"({s.direction}, {s.turns:.1f} turns at {s.alt_amsl_m:.0f} m AMSL"
                         + (f", {s.groundspeed_ms:.1f} m/s" if s.groundspeed_ms is not None else "")
                         + f"); model residual {res:+.2f} m")
        if self.planned_circle_m is not None:
            if self.flown_for_plan_m is not None:
                lines.append(f"  the plan expected a {self.planned_circle_m:.1f} m circle for {self.plan_commanded_m:.0f} m "
                             f"commanded; flown {self.flown_for_plan_m:.1f} m "
                             f"({self.flown_for_plan_m - self.planned_circle_m:+.1f} m)")
            if self.command_for_plan_m is not None:
                lines.append(f"  to fly the planned {self.planned_circle_m:.1f} m circle command {self.command_for_plan_m:.1f} m"
                             + (f" (stored as {self.command_for_plan_stored_m:g} m)"
                                if self.command_for_plan_stored_m is not None else ""))
        for n in self.notes:
            lines.append(f"  note: {n}")
        return "\n".join(lines)

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model file the planner reads (:meth:`LoiterModel.save` format plus the evidence)."""
        d = self.model.to_dict()
        d["calibration"] = self.to_dict()
        return write_text_atomic(path, json.dumps(d, indent=2, allow_nan=False) + "\n")


def _rolling(a: np.ndarray, w: int) -> tuple[np.ndarray, np.ndarray]:
    """Centred rolling mean and standard deviation over ``w`` samples (edges shortened)."""
    n = a.size
    c1 = np.concatenate([[0.0], np.cumsum(a)])
    c2 = np.concatenate([[0.0], np.cumsum(a * a)])
    i = np.arange(n)
    lo = np.clip(i - w // 2, 0, n)
    hi = np.clip(i + w // 2 + 1, 0, n)
    cnt = hi - lo
    mean = (c1[hi] - c1[lo]) / cnt
    var = np.maximum((c2[hi] - c2[lo]) / cnt - mean * mean, 0.0)
    return mean, np.sqrt(var)


def _clean(track: Track) -> Track:
    m = np.isfinite(track.t_s) & np.isfinite(track.lat) & np.isfinite(track.lon)
    order = np.flatnonzero(m)[np.argsort(track.t_s[m], kind="stable")]
    t = track.t_s[order]
    keep = order[np.concatenate([[True], np.diff(t) > 0])] if t.size else order
    opt = lambda a: None if a is None else a[keep]  # noqa: E731
    return Track(track.t_s[keep], track.lat[keep], track.lon[keep], track.alt_m[keep], opt(track.heading_deg),
                 opt(track.groundspeed_ms), opt(track.alt_amsl_m), track.source, track.notes)


def find_loiters(track: Track, centre_lat: float, centre_lon: float, radius_hint_m: Optional[float] = None,
                 min_turns: float = 1.0) -> list[dict]:
    """Steady loiters about a centre: dicts of radius mean/std (m), turns, direction, time span (s).

    ``radius_hint_m``: about the smallest radius expected (sets the window: a third of its turn;
    default the median distance from the centre). See the module docstring for the rule. Sorted by
    radius.
    """
    tr = _clean(track)
    if len(tr) < 10:
        return []
    frame = LocalFrame(centre_lat, centre_lon)
    x, y = tr.to_local(frame)
    r = np.hypot(x, y)
    ang = np.unwrap(np.arctan2(y, x))
    t = tr.t_s
    dt = float(np.median(np.diff(t)))
    gs = tr.groundspeed_ms
    # typical speed from the positions (a logged speed field may be missing or zero)
    v = float(np.median(np.hypot(np.diff(x), np.diff(y)) / np.maximum(np.diff(t), 1e-9)))
    # window: a third of a turn of the smallest radius expected
    r_typ = float(radius_hint_m) if radius_hint_m else float(np.median(r))
    w = int(max(5, round((2 * math.pi * r_typ / max(v, 1.0)) / 3.0 / dt)))
    mean, std = _rolling(r, w)
    amean, _ = _rolling(ang, w)
    rate = np.gradient(amean, t)
    # radial drift over one window: a spiral between radii is not a loiter
    n = r.size
    i = np.arange(n)
    ia, ib = np.clip(i - w // 2, 0, n - 1), np.clip(i + w // 2, 0, n - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        drift = np.abs(mean[ib] - mean[ia]) / np.maximum(t[ib] - t[ia], 1e-9)
    steady = ((std < np.maximum(2.0, 0.02 * mean)) & (np.abs(rate) * mean > 0.5 * max(v, 1.0))
              & (drift < MAX_DRIFT_MS))
    gaps = np.concatenate([[False], np.diff(t) > max(1.0, 5 * dt)])
    m = steady
    prev = np.concatenate([[False], m[:-1]]) & ~gaps
    nxt = np.concatenate([m[1:] & ~gaps[1:], [False]])
    starts = np.flatnonzero(m & ~prev)
    ends = np.flatnonzero(m & ~nxt)
    runs = []
    for a, b in zip(starts, ends):
        turns = abs(ang[b] - ang[a]) / (2 * math.pi)
        if turns < min_turns:
            continue
        sl = slice(a, b + 1)
        alt_amsl = float(np.nanmean(tr.alt_amsl_m[sl])) if tr.alt_amsl_m is not None and \
            np.isfinite(tr.alt_amsl_m[sl]).any() else float("nan")
        runs.append({
            "radius_m": float(r[sl].mean()), "std_m": float(r[sl].std()), "turns": float(turns),
            "direction": "ccw" if ang[b] > ang[a] else "cw", "t0": float(t[a]), "t1": float(t[b]),
            "n": int(b - a + 1), "alt_m": float(np.mean(tr.alt_m[sl])), "alt_amsl_m": alt_amsl,
            "groundspeed_ms": float(np.nanmean(gs[sl])) if gs is not None and np.isfinite(gs[sl]).any() else None,
        })
    runs.sort(key=lambda d: d["radius_m"])
    # merge runs of about the same radius (the same loiter interrupted, or flown twice)
    merged: list[dict] = []
    for d in runs:
        if merged and abs(d["radius_m"] - merged[-1]["radius_m"]) <= max(3.0, 0.04 * merged[-1]["radius_m"]):
            p = merged[-1]
            n = p["n"] + d["n"]
            # pooled mean and standard deviation of the two runs
            second = (p["n"] * (p["std_m"] ** 2 + p["radius_m"] ** 2) + d["n"] * (d["std_m"] ** 2 + d["radius_m"] ** 2)) / n
            mean = (p["n"] * p["radius_m"] + d["n"] * d["radius_m"]) / n
            p["std_m"] = math.sqrt(max(second - mean * mean, 0.0))
            p["radius_m"] = mean
            p["turns"] += d["turns"]
            p["t0"], p["t1"] = min(p["t0"], d["t0"]), max(p["t1"], d["t1"])
            for k in ("alt_m", "alt_amsl_m"):
                p[k] = (p[k] * p["n"] + d[k] * d["n"]) / n
            if d["groundspeed_ms"] is not None and p["groundspeed_ms"] is not None:
                p["groundspeed_ms"] = (p["groundspeed_ms"] * p["n"] + d["groundspeed_ms"] * d["n"]) / n
            p["n"] = n
        else:
            merged.append(dict(d))
    return merged


def targets_from_log(log: FlightLog) -> list[LoiterTarget]:
    """Loiter centres and |commanded radii| from the mission items recorded in a log."""
    groups: list[tuple[float, float, set]] = []
    for it in log.loiter_items():
        rad = abs(it.param3)
        if rad <= 1.0:
            continue  # "use WP_LOITER_RAD": unknown from the log
        for g in groups:
            gx, gy = LocalFrame(g[0], g[1]).to_local(it.lat, it.lon)
            if math.hypot(gx, gy) <= CENTRE_MERGE_M:
                g[2].add(rad)
                break
        else:
            groups.append((it.lat, it.lon, {rad}))
    return [LoiterTarget(a, b, tuple(sorted(s)), "mission items in the log") for a, b, s in groups]


def calibrate(tracks: Sequence[Track], targets: Sequence[LoiterTarget], *, plan: Optional["Plan"] = None,
              home_alt_amsl_m: Optional[float] = None,
              use_eas2tas: bool = True, prior: Optional["LoiterModel"] = None) -> Calibration:
    """Fit a :class:`~loiterpath.mission.loiter_model.LoiterModel` from loiters in ``tracks``.

    ``targets``: where and at which commanded radii the vehicle loitered. ``plan`` (optional) adds
    the comparison with its planned circle and what to command instead, and its ``home`` altitude.
    ``home_alt_amsl_m`` converts altitudes above home to AMSL when the track has no AMSL altitude.
    ``prior``: the model whose gain is kept when only one radius was flown (default: the planner's
    default, ``LoiterModel.for_l1_period()``). Raises :class:`InputError` when the loiters found do
    not match the commanded radii.
    """
    from ..mission.loiter_model import LoiterModel

    notes: list[str] = []
    if prior is None:
        prior = LoiterModel.for_l1_period(use_eas2tas=use_eas2tas)
    if home_alt_amsl_m is None and plan is not None and plan.home is not None:
        home_alt_amsl_m = float(plan.home[2])
    samples: list[LoiterSample] = []
    for tgt in targets:
        cmds = sorted(set(float(c) for c in tgt.commanded_m))
        found: list[dict] = []
        for tr in tracks:
            found += find_loiters(tr, tgt.centre_lat, tgt.centre_lon, radius_hint_m=min(cmds))
        if not found:
            raise InputError(f"no steady loiter of at least one turn about {tgt.centre_lat:.6f}, "
                             f"{tgt.centre_lon:.6f} in the track(s) (centre from {tgt.source})")
        if len(found) > len(cmds):
            notes.append(f"{len(found)} steady loiters about the centre, {len(cmds)} commanded radii: "
                         "kept the longest")
            found = sorted(sorted(found, key=lambda d: -(d["t1"] - d["t0"]))[:len(cmds)], key=lambda d: d["radius_m"])
        if len(found) < len(cmds):
            radii = ", ".join(f"{d['radius_m']:.1f}" for d in found)
            wanted = ", ".join(f"{c:g}" for c in cmds)
            raise InputError(f"found {len(found)} steady loiter(s) (radii {radii} m) but {len(cmds)} commanded "
                             f"radii ({wanted} m); give the radii that were flown with --commanded")
        for c, d in zip(cmds, found):
            alt = d["alt_amsl_m"]
            if not math.isfinite(alt):
                if home_alt_amsl_m is None:
                    home_alt_amsl_m = 0.0
                    notes.append("no AMSL altitude in the track and no home altitude: assumed home at sea level")
                alt = d["alt_m"] + home_alt_amsl_m
            samples.append(LoiterSample(c, d["radius_m"], d["std_m"], float(alt), d["groundspeed_ms"], d["turns"],
                                        d["direction"], d["t0"], d["t1"], tgt.centre_lat, tgt.centre_lon))
    if not samples:
        raise InputError("no loiter targets to calibrate against (give a plan, --commanded or a log with loiter items)")
    base = LoiterModel(gain=1.0, offset_m=0.0, use_eas2tas=use_eas2tas)
    a = np.asarray([base.flown_radius(s.commanded_m, s.alt_amsl_m) for s in samples])
    f = np.asarray([s.flown_m for s in samples])
    if len({s.commanded_m for s in samples}) >= 2:
        A = np.column_stack([a, np.ones_like(a)])
        (gain, offset), *_ = np.linalg.lstsq(A, f, rcond=None)
        if not (gain > 0):
            raise OperationError(f"the fitted gain is {gain:.3f} (flown radius does not grow with the commanded one)")
        method = f"gain and offset fitted to {len(samples)} loiters"
    else:
        gain = prior.gain
        offset = float(np.mean(f - gain * a))
        method = f"offset fitted to one commanded radius; gain kept at {gain:.4f} from the prior model"
    model = LoiterModel(gain=float(gain), offset_m=float(offset), use_eas2tas=use_eas2tas)
    res = tuple(float(model.flown_radius(s.commanded_m, s.alt_amsl_m) - s.flown_m) for s in samples)
    cal = Calibration(model, tuple(samples), res, method, tuple(notes))
    if plan is not None:
        alt = (home_alt_amsl_m or 0.0) + float(plan.loiter_alt_m)
        flown = [s.flown_m for s in samples if abs(s.commanded_m - plan.commanded_radius_m) < 0.5]
        cmd = float(model.commanded_for(plan.circle_radius_m, alt))
        stored = None
        try:
            from ..mission.quantize import representable_loiter_radius

            stored = float(representable_loiter_radius(cmd, plan.autopilot)) if cmd > 1.0 else None
        except (ImportError, InputError, ValueError):
            stored = None
        cal = Calibration(model, tuple(samples), res, method, tuple(notes), float(plan.circle_radius_m),
                          float(plan.commanded_radius_m), float(np.mean(flown)) if flown else None,
                          cmd, stored)
    return cal
