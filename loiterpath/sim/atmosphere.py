"""International Standard Atmosphere (troposphere) and the EAS-to-TAS ratio ArduPilot uses.

Altitudes are geopotential metres above mean sea level; the model is the ISA troposphere
(valid below 11 km): sea-level 288.15 K, 101325 Pa, lapse rate 6.5 K/km.
"""

from __future__ import annotations

import math

SEA_LEVEL_TEMPERATURE_K = 288.15
SEA_LEVEL_PRESSURE_PA = 101325.0
SEA_LEVEL_DENSITY_KG_M3 = 1.225
LAPSE_RATE_K_PER_M = 0.0065
GAS_CONSTANT_AIR = 287.05287  # J/(kg K)
GRAVITY_MSS = 9.80665
_EXPONENT = GRAVITY_MSS / (LAPSE_RATE_K_PER_M * GAS_CONSTANT_AIR)  # about 5.2559


def temperature_k(alt_amsl_m: float) -> float:
    """ISA temperature (K) at ``alt_amsl_m`` metres AMSL (clamped to the troposphere)."""
    h = min(max(alt_amsl_m, -1000.0), 11000.0)
    return SEA_LEVEL_TEMPERATURE_K - LAPSE_RATE_K_PER_M * h


def pressure_pa(alt_amsl_m: float) -> float:
    """ISA static pressure (Pa) at ``alt_amsl_m`` metres AMSL."""
    return SEA_LEVEL_PRESSURE_PA * (temperature_k(alt_amsl_m) / SEA_LEVEL_TEMPERATURE_K) ** _EXPONENT


def density_kg_m3(alt_amsl_m: float) -> float:
    """ISA air density (kg/m^3) at ``alt_amsl_m`` metres AMSL."""
    return pressure_pa(alt_amsl_m) / (GAS_CONSTANT_AIR * temperature_k(alt_amsl_m))


def eas2tas(alt_amsl_m: float) -> float:
    """True airspeed / equivalent airspeed at ``alt_amsl_m``: sqrt(rho0 / rho), 1 at sea level.

    ArduPilot scales airspeed targets by this ratio and loiter radii by its square.
    """
    return math.sqrt(SEA_LEVEL_DENSITY_KG_M3 / density_kg_m3(alt_amsl_m))
