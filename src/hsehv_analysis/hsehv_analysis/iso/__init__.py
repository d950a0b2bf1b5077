"""ISO 18738-1 ride quality, one job per module.

- ``weighting``: the Wd/Wk weightings and the 10 Hz motion low-pass;
- ``vibration``, ``motion``, ``sound``: the statistics of a run (pk-pk, A95; acceleration, jerk,
  velocity; sound levels);
- ``kinematics``: velocity and distance from z; ``clock``: the stream clock; ``runs``: run detection;
- ``boundaries``: boundaries 0-3 of a run; ``limits``: limit presets and verdicts;
- ``analysis``: the analysis of a run and of a stream of chunks; ``livestream``: the live core of the
  analyser node; ``report``: JSON-ready dicts, the text table and the figures.
"""
