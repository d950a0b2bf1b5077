"""hsehv_sim: horizontal vibration of a high-speed elevator car (2-DOF model, precise integration).

The library modules import without ROS; the ROS 2 nodes live in :mod:`hsehv_sim.nodes`.
"""

__version__ = '0.1.0'
