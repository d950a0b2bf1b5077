"""ISO 18738-1 ride-quality analysis of lift recordings (hsehv).

The library modules are ROS-free; ``hsehv_analysis.nodes`` holds the rclpy nodes.
SI units throughout (m/s^2, m/s, m, s); mg only in reports (1 mg = 9.80665e-3 m/s^2).
"""

from __future__ import annotations

from hsehv_core.units import MG  # documented here (docs/development.md); defined in hsehv_core

__all__ = ['MG']
