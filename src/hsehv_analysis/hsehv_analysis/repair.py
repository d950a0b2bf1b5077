"""Command line of the bag repair: ``python -m hsehv_analysis.repair BAG...``.

The work is in :mod:`hsehv_analysis.recordings.repair` (tolerant MCAP scan, crashed-bag reader,
repairer); the names are re-exported here for the callers that import them from this module.
One line per bag; exit 2 with one line for a bag it cannot repair.
"""

from __future__ import annotations

import argparse
import sys

from hsehv_analysis.recordings.repair import (
    REPAIR_COMMAND,
    RESERVE_NAME,
    CrashedBag,
    RepairError,
    RepairResult,
    needs_recovery,
    repair,
    repair_hint,
    storage_file,
)

__all__ = [
    'REPAIR_COMMAND',
    'RESERVE_NAME',
    'CrashedBag',
    'RepairError',
    'RepairResult',
    'main',
    'needs_recovery',
    'repair',
    'repair_hint',
    'storage_file',
]


def main(argv: list[str] | None = None) -> int:
    """Repair each bag named; one line per bag; exit 2 if any could not be repaired."""
    p = argparse.ArgumentParser(
        prog=REPAIR_COMMAND,
        description='Rebuild index, footer and metadata.yaml of bags left by a crash (MCAP, sqlite3).',
    )
    p.add_argument('bags', nargs='+', metavar='BAG', help='bag folder, .mcap or .db3 file')
    args = p.parse_args(argv)
    rc = 0
    for name in args.bags:
        try:
            print(repair(name).line(), flush=True)
        except RepairError as err:
            print(f'error: {err}', file=sys.stderr, flush=True)
            rc = 2
        except OSError as err:
            print(f'error: {name}: {err.strerror or err}', file=sys.stderr, flush=True)
            rc = 2
    return rc


if __name__ == '__main__':
    sys.exit(main())
