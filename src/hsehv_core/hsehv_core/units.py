"""Physical constants every package uses (SI units)."""

from __future__ import annotations

G = 9.80665
"""Standard gravity [m/s^2]."""
MG = G * 1e-3
"""One milli-g [m/s^2] (9.80665e-3)."""
