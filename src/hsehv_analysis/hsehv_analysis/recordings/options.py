"""Reader options shared by every format (:class:`SourceOptions`, CSV time units)."""

from __future__ import annotations

from dataclasses import dataclass

from hsehv_analysis.errors import ConfigError
from hsehv_analysis.recordings.recording import parse_axes

TIME_UNITS = {'s': 1.0, 'ms': 1e-3, 'us': 1e-6, 'ns': 1e-9}
"""Time units of CSV time columns and their factor to seconds."""


@dataclass
class SourceOptions:
    """Reader options."""

    topic: str | None = None
    """Bag acceleration topic; None: every acceleration topic of the bag, each analysed on its own."""
    sound_topic: str | None = None
    axes: str = 'x,y,z'
    """Source axes for ISO X, Y, Z with signs, e.g. "-y,x,z"."""
    stamp: str = 'header'
    """Bag time source: header stamps or log (receive) times."""
    columns: str | None = None
    """CSV column mapping "t=NAME,x=NAME,y=NAME,z=NAME,sound=NAME" (names or 1-based numbers)."""
    time_unit: str | None = None
    """Unit of the CSV time column: s, ms, us or ns; None: the format's own or s."""
    accel_unit: str | None = None
    """Unit of the CSV acceleration columns: m/s2, g or mg; None: from the header or m/s2."""
    empty_cells: str | None = None
    """CSV empty cells: "interpolate" (asynchronous rows) or "reject"; None: the format's default."""

    def __post_init__(self) -> None:
        """Validate."""
        parse_axes(self.axes)
        if self.stamp not in ('header', 'log'):
            msg = f'stamp must be header or log, got {self.stamp!r}'
            raise ConfigError(msg)
        if self.time_unit is not None and self.time_unit not in TIME_UNITS:
            msg = f'time unit must be one of {", ".join(TIME_UNITS)}, got {self.time_unit!r}'
            raise ConfigError(msg)
        if self.accel_unit is not None and self.accel_unit not in ('m/s2', 'g', 'mg'):
            msg = f'acceleration unit must be m/s2, g or mg, got {self.accel_unit!r}'
            raise ConfigError(msg)
        if self.empty_cells is not None and self.empty_cells not in ('interpolate', 'reject'):
            msg = f'empty cells must be interpolate or reject, got {self.empty_cells!r}'
            raise ConfigError(msg)
