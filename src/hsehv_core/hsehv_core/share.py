"""The one lookup of a package's share files (``config/*.yaml``, ``msg/*.msg``): the copy that belongs
to the code that runs.

- An installed package (its module lies under a colcon install prefix) reads
  ``<prefix>/share/<package>/<relative>``, found beside the module, else through the ament index.
- A package run from the source tree (``src/<package>/<package>/``, beside its ``package.xml``: the
  tests and ``python -m`` with src/ on the path) reads ``src/<package>/<relative>``.

So a node and a command line that import the same copy of a package read the same file.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path


def package_file(package: str, relative: str) -> Path:
    """``<relative>`` of ``package``'s share (installed) or source folder (run from source).

    FileNotFoundError when ``package`` cannot be found at all."""
    spec = importlib.util.find_spec(package)
    origin = Path(spec.origin) if spec is not None and spec.origin else None
    if origin is not None:
        root = origin.parent.parent
        if (root / 'package.xml').is_file() and origin.parent.name == package:
            return root / relative  # the source tree
        for parent in origin.parents:
            share = parent / 'share' / package
            if (share / 'package.xml').is_file():
                return share / relative
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        get_package_share_directory = None
    if get_package_share_directory is not None:
        try:
            return Path(get_package_share_directory(package)) / relative
        except (LookupError, ValueError):
            pass
    msg = f'package {package} not found (neither installed nor on the source path)'
    raise FileNotFoundError(msg)
