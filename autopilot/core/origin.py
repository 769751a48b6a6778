"""The global origin of the local NED frame, and conversions between the two.

The origin is set by SET_GPS_GLOBAL_ORIGIN (exact, in degE7, kept until the next one or a
reboot, as ArduPilot's EKF origin is) or by the parameters NAV_ORIGIN_LAT / NAV_ORIGIN_LON
(degrees, stored as REAL32 like every parameter: about 0.5 m of latitude and 1.3 m of
longitude resolution; both 0 means none). GPS_INPUT fixes set it when there is none, so that
their first position is where the local estimate already is.

Over the few kilometres a glider of this scale covers, the flat-earth (equirectangular)
conversion about the origin is good to centimetres: metres north per degree of latitude and
east per degree of longitude from the WGS-84 radii of curvature at the origin's latitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

DEG_E7 = 1e7
_A_M = 6378137.0  # WGS-84 semi-major axis
_E2 = 6.69437999014e-3  # WGS-84 first eccentricity squared


@dataclass(frozen=True, slots=True)
class GlobalOrigin:
    """Latitude and longitude (degE7) and altitude (mm above MSL) of the local frame's origin."""

    lat_e7: int
    lon_e7: int
    alt_mm: int = 0

    def __post_init__(self) -> None:
        if not (-90 * DEG_E7 <= self.lat_e7 <= 90 * DEG_E7
                and -180 * DEG_E7 <= self.lon_e7 <= 180 * DEG_E7):
            raise ValueError(f"origin {self.lat_e7 / DEG_E7}, {self.lon_e7 / DEG_E7} deg is not "
                             "a latitude and longitude")

    def _metres_per_degree(self) -> tuple[float, float]:
        lat = math.radians(self.lat_e7 / DEG_E7)
        s2 = math.sin(lat) ** 2
        meridional = _A_M * (1.0 - _E2) / (1.0 - _E2 * s2) ** 1.5
        normal = _A_M / math.sqrt(1.0 - _E2 * s2)
        return math.radians(meridional), math.radians(normal * math.cos(lat))

    def local_from_global(self, lat_e7: float, lon_e7: float) -> tuple[float, float]:
        """(north, east) in m of a latitude and longitude in degE7."""
        per_lat, per_lon = self._metres_per_degree()
        d_lon = math.remainder(lon_e7 - self.lon_e7, 360 * DEG_E7)
        return (lat_e7 - self.lat_e7) / DEG_E7 * per_lat, d_lon / DEG_E7 * per_lon

    def global_from_local(self, north_m: float, east_m: float) -> tuple[int, int]:
        """(lat, lon) in degE7 of a local (north, east) in m."""
        per_lat, per_lon = self._metres_per_degree()
        lat = self.lat_e7 + north_m / per_lat * DEG_E7
        lon = self.lon_e7 + (east_m / per_lon * DEG_E7 if per_lon > 0.0 else 0.0)
        lon = math.remainder(lon, 360 * DEG_E7)
        return round(lat), round(lon)
