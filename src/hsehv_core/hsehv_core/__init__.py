"""What every hsehv package shares, without ROS (numpy, and pyarrow/dask where a helper needs them).

- :mod:`hsehv_core.units`: ``G`` and ``MG`` (1 mg in m/s^2);
- :mod:`hsehv_core.cliargs`: the exit-2 one-line parser, ``finite``/``positive``, cluster arguments;
- :mod:`hsehv_core.paths`: input and output path checks (special files refused before opening);
- :mod:`hsehv_core.text`: ``one_line`` (an error's message on one line);
- :mod:`hsehv_core.jsonable`: JSON-ready numbers (NaN -> null, numpy -> Python);
- :mod:`hsehv_core.tables`: Parquet or CSV by the file's extension, written atomically;
- :mod:`hsehv_core.progress`: a progress line for a count of finished items;
- :mod:`hsehv_core.cluster`: the Dask client (an existing scheduler or a local cluster).
"""

from __future__ import annotations

from .units import MG, G

__all__ = ['G', 'MG']
