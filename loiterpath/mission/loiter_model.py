"""How big a circle ArduPlane really flies for a commanded loiter radius.

ArduPlane's L1 controller scales a commanded radius ``r`` by EAS2TAS^2 at altitude (unless
NAVL1_LIM_BANK is set) and then settles a little outside that circle. Measured in SITL
(``/work/shared/reference/ardupilot-flight.md``, NAVL1_PERIOD 15, home 584 m AMSL, 100 m up):

=================  =============  ======================  ==========================
commanded (m)      flown (m)      ISA EAS2TAS^2 * r (m)   default model (m)
=================  =============  ======================  ==========================
80                 96.5           85.5                    96.4
100                116            106.8                   115.9
120                136            128.2                   135.9
150                about 166      160.3                   166.6
80, sea level      91.5           80.0                    91.5
80, period 10      90.4           85.5                    90.6
=================  =============  ======================  ==========================

The outward offset shrinks as the radius grows: offset * flown radius is nearly constant
(1064, 1062, 1060 m^2 at 80-120 m, 1052 at sea level). That is what a steady shortfall of lateral
acceleration proportional to the centripetal one, corrected by the L1 loop's radial gain
``Kx = (2 pi / period)^2``, gives: ``offset = K / R`` with ``K`` proportional to period^2 (the
period-10 row: 446 m^2, (10/15)^2 of 1003). So the model is

    flown R = scale * gain * commanded + offset_m + offset_area_m2 / R

(``scale`` = ISA EAS2TAS^2 at the loiter altitude AMSL), solved for R. The default
(:meth:`LoiterModel.for_l1_period`) is gain 1, offset_m 0, ``offset_area_m2 = 1050 (T/15)^2``;
it fits all six rows within 0.6 m, and it is also what the embedded simulator flies (which
settles small loiters at 51-57 m for 25-35 m commanded, where a straight-line fit through the
80-150 m rows would say 42-52 m). ``calibrate`` fits ``gain`` and ``offset_m`` (the linear form,
``offset_area_m2`` 0), which is exact enough over the radii it was flown at.

``LoiterModel()`` with no arguments is the plain constant-offset form (gain 1, offset 11 m, the
reference's "10-12 m" at 80-100 m).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..atomic import write_text_atomic
from ..errors import InputError

MODEL_FORMAT = "loiterpath-loiter-model"
MODEL_VERSION = 1

#: Constant outward offset (m) of the plain model ``LoiterModel()``.
DEFAULT_OFFSET_M = 11.0
#: Fit of the SITL figures at NAVL1_PERIOD 15 s (module docstring): offset * flown radius, m^2.
REFERENCE_PERIOD_S = 15.0
REFERENCE_OFFSET_AREA_M2 = 1050.0
#: The straight-line fit of the 80-150 m rows (gain, offset m), for reference.
LINEAR_FIT_GAIN = 0.927
LINEAR_FIT_OFFSET_M = 17.2

# ISA troposphere.
_T0_K = 288.15
_LAPSE_K_PER_M = 0.0065
_G = 9.80665
_R_AIR = 287.05287
_DENSITY_EXPONENT = _G / (_LAPSE_K_PER_M * _R_AIR) - 1.0  # rho/rho0 = (T/T0)^this


def eas2tas(alt_amsl_m):
    """ISA ratio of true to equivalent airspeed, sqrt(rho0/rho), at ``alt_amsl_m`` metres AMSL.

    1 at sea level, about 1.034 at 684 m. Scalars or arrays; altitudes are clamped to -1..11 km.
    """
    if isinstance(alt_amsl_m, (int, float)):  # scalar fast path (the planner's case)
        h = min(max(float(alt_amsl_m), -1000.0), 11000.0)
        return ((_T0_K - _LAPSE_K_PER_M * h) / _T0_K) ** (-0.5 * _DENSITY_EXPONENT)
    h = np.clip(np.asarray(alt_amsl_m, dtype=float), -1000.0, 11000.0)
    ratio = ((_T0_K - _LAPSE_K_PER_M * h) / _T0_K) ** _DENSITY_EXPONENT
    out = 1.0 / np.sqrt(ratio)
    return float(out) if out.ndim == 0 else out


def _number(name: str, value, *, positive: bool = False) -> float:
    if isinstance(value, bool):
        raise InputError(f"{name} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or (positive and v <= 0.0):
        raise InputError(f"{name} must be {'> 0' if positive else 'finite'}, got {value!r}")
    return v


@dataclass(frozen=True)
class LoiterModel:
    """Flown loiter radius R (m) = ``scale * gain * commanded + offset_m + offset_area_m2 / R``.

    ``scale`` is ISA EAS2TAS^2 at the loiter altitude AMSL when ``use_eas2tas`` (ArduPlane's default;
    False models NAVL1_LIM_BANK set or an autopilot without the scaling), else 1. Radii in metres,
    ``offset_area_m2`` in m^2 (0: the linear model).
    """

    gain: float = 1.0
    offset_m: float = DEFAULT_OFFSET_M
    use_eas2tas: bool = True
    offset_area_m2: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", _number("loiter model gain", self.gain, positive=True))
        object.__setattr__(self, "offset_m", _number("loiter model offset_m", self.offset_m))
        if not isinstance(self.use_eas2tas, (bool, np.bool_)):
            raise InputError(f"loiter model use_eas2tas must be true or false, got {self.use_eas2tas!r}")
        object.__setattr__(self, "use_eas2tas", bool(self.use_eas2tas))
        k = _number("loiter model offset_area_m2", self.offset_area_m2)
        if k < 0.0:
            raise InputError(f"loiter model offset_area_m2 must be >= 0, got {k:g}")
        object.__setattr__(self, "offset_area_m2", k)

    @classmethod
    def for_l1_period(cls, period_s: float = REFERENCE_PERIOD_S, use_eas2tas: bool = True) -> "LoiterModel":
        """Default model for NAVL1_PERIOD ``period_s`` (s): the SITL fit, ``offset_area_m2`` scaled
        by (period/15)^2 (module docstring)."""
        p = _number("l1_period_s", period_s, positive=True)
        k = (p / REFERENCE_PERIOD_S) ** 2
        return cls(gain=1.0, offset_m=0.0, use_eas2tas=use_eas2tas, offset_area_m2=REFERENCE_OFFSET_AREA_M2 * k)

    def scale(self, alt_amsl_m: float):
        """The altitude factor: EAS2TAS^2 at ``alt_amsl_m`` (m AMSL) when ``use_eas2tas``, else 1."""
        if isinstance(alt_amsl_m, (int, float)):
            return eas2tas(alt_amsl_m) ** 2 if self.use_eas2tas else 1.0
        if not self.use_eas2tas:
            return 1.0 if np.ndim(alt_amsl_m) == 0 else np.ones(np.shape(alt_amsl_m))
        return eas2tas(alt_amsl_m) ** 2

    def nav_radius(self, commanded_m, alt_amsl_m: float = 0.0):
        """The circle ArduPlane's L1 controller aims at (m): ``scale * commanded``, before the offset.

        This is the radius its loiter-exit test projects the aircraft onto.
        """
        if isinstance(commanded_m, (int, float)):
            return self.scale(alt_amsl_m) * abs(float(commanded_m))
        return self.scale(alt_amsl_m) * np.abs(np.asarray(commanded_m, dtype=float))

    def flown_radius(self, commanded_m, alt_amsl_m: float = 0.0):
        """Radius (m) flown for a commanded |radius| ``commanded_m`` (m) at ``alt_amsl_m`` (m AMSL)."""
        k = self.offset_area_m2
        if isinstance(commanded_m, (int, float)):
            x = self.scale(alt_amsl_m) * self.gain * abs(float(commanded_m)) + self.offset_m
            return 0.5 * (x + math.sqrt(x * x + 4.0 * k)) if k > 0.0 else x
        x = self.scale(alt_amsl_m) * self.gain * np.abs(np.asarray(commanded_m, dtype=float)) + self.offset_m
        out = 0.5 * (x + np.sqrt(x * x + 4.0 * k)) if k > 0.0 else x
        return float(out) if np.ndim(out) == 0 else out

    def commanded_for(self, flown_m, alt_amsl_m: float = 0.0):
        """Commanded radius (m, unquantised) that flies a circle of ``flown_m`` metres.

        May be <= 0 when ``flown_m`` is below what any commanded radius flies; the caller checks.
        """
        if isinstance(flown_m, (int, float)):
            r = float(flown_m)
            extra = self.offset_area_m2 / r if r > 0.0 else math.inf
            return (r - self.offset_m - extra) / (self.scale(alt_amsl_m) * self.gain)
        r = np.asarray(flown_m, dtype=float)
        with np.errstate(divide="ignore"):
            extra = np.where(r > 0.0, self.offset_area_m2 / np.where(r > 0.0, r, 1.0), np.inf)
        out = (r - self.offset_m - extra) / (self.scale(alt_amsl_m) * self.gain)
        return float(out) if np.ndim(out) == 0 else out

    def to_dict(self) -> dict:
        return {"format": MODEL_FORMAT, "version": MODEL_VERSION, "gain": self.gain,
                "offset_m": self.offset_m, "use_eas2tas": self.use_eas2tas,
                "offset_area_m2": self.offset_area_m2}

    @classmethod
    def from_dict(cls, d: dict) -> "LoiterModel":
        """Inverse of :meth:`to_dict`; :class:`InputError` on a malformed description."""
        if not isinstance(d, dict):
            raise InputError("loiter model: expected a JSON object")
        if d.get("format", MODEL_FORMAT) != MODEL_FORMAT:
            raise InputError(f"loiter model: not a loiter model (format {d.get('format')!r})")
        if d.get("version", MODEL_VERSION) != MODEL_VERSION:
            raise InputError(f"loiter model: unsupported version {d.get('version')!r}")
        missing = [k for k in ("gain", "offset_m") if k not in d]
        if missing:
            raise InputError(f"loiter model: missing {', '.join(missing)}")
        return cls(gain=d["gain"], offset_m=d["offset_m"], use_eas2tas=d.get("use_eas2tas", True),
                   offset_area_m2=d.get("offset_area_m2", 0.0))

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model as JSON, atomically."""
        return write_text_atomic(path, json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def load(cls, path: str | os.PathLike) -> "LoiterModel":
        """Read a model saved by :meth:`save`; :class:`InputError` naming the file on any problem."""
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise InputError(f"loiter model {p}: cannot read ({exc.strerror or exc})") from None
        except UnicodeDecodeError:
            raise InputError(f"loiter model {p}: not a text file") from None
        try:
            d = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"loiter model {p}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
        try:
            return cls.from_dict(d)
        except InputError as exc:
            raise InputError(f"{p}: {exc}") from None
