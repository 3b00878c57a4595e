"""U.S. Standard Atmosphere 1976, 0-84.852 km geopotential (seven layers).

Only what the flight condition needs: temperature, pressure, density and speed
of sound at a geometric altitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from safeio.errors import ConfigError

R_EARTH_M = 6_356_766.0  # effective Earth radius for geopotential altitude [m]
G0 = 9.80665  # standard gravity [m/s^2]
R_AIR = 287.052_87  # specific gas constant of air [J/(kg K)]
GAMMA_AIR = 1.4  # ratio of specific heats [-]
# layer base: geopotential altitude [m], temperature [K], pressure [Pa], lapse rate [K/m]
_LAYERS = (
    (0.0, 288.15, 101_325.0, -0.0065),
    (11_000.0, 216.65, 22_632.06, 0.0),
    (20_000.0, 216.65, 5_474.889, 0.001),
    (32_000.0, 228.65, 868.0187, 0.0028),
    (47_000.0, 270.65, 110.9063, 0.0),
    (51_000.0, 270.65, 66.93887, -0.0028),
    (71_000.0, 214.65, 3.956420, -0.002),
)
#: top of the model as a geometric altitude [m]; its geopotential altitude is 84 852.05 m
TOP_GEOMETRIC_M = 86_000.0


@dataclass(frozen=True)
class Atmosphere:
    """Air properties at one altitude.

    Attributes
    ----------
    temperature_K, pressure_Pa, density_kg_m3, speed_of_sound_m_s : float
    """

    temperature_K: float
    pressure_Pa: float
    density_kg_m3: float
    speed_of_sound_m_s: float


def standard_atmosphere(altitude_m: float) -> Atmosphere:
    """US 1976 standard atmosphere at a geometric altitude.

    Parameters
    ----------
    altitude_m : float
        Geometric altitude above sea level [m], 0 to about 86 km.

    Returns
    -------
    Atmosphere

    Examples
    --------
    >>> round(standard_atmosphere(35_000.0).density_kg_m3, 7)
    0.0084634
    """
    z = float(altitude_m)
    if not (0.0 <= z <= TOP_GEOMETRIC_M):  # the range VehicleModel.altitude_m declares
        raise ConfigError("altitude_m", "must lie in [0, 86000] m (US 1976 range)", altitude_m)
    h = R_EARTH_M * z / (R_EARTH_M + z)
    base = max(layer for layer in _LAYERS if layer[0] <= h)
    h_b, t_b, p_b, lapse = base
    gmr = G0 / R_AIR
    temperature = t_b + lapse * (h - h_b)
    if lapse == 0.0:
        pressure = p_b * math.exp(-gmr * (h - h_b) / t_b)
    else:
        pressure = p_b * (t_b / temperature) ** (gmr / lapse)
    density = pressure / (R_AIR * temperature)
    return Atmosphere(temperature, pressure, density, math.sqrt(GAMMA_AIR * R_AIR * temperature))
