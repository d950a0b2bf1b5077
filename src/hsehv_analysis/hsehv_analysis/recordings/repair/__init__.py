"""Bags left by a crash: read them up to the last complete message, and repair them in place.

A recorder killed (SIGKILL, power cut) or stopped by a full disk leaves

- an MCAP file without summary and footer (rosbags refuses it: "File end magic is invalid"), possibly
  ending in a chunk cut in the middle, and no ``metadata.yaml``;
- an sqlite3 file with its write-ahead log (``.db3-wal``) beside it and no ``metadata.yaml``. rosbags
  opens sqlite3 bags ``immutable``, which ignores the log: it would silently miss the messages
  committed since the last checkpoint.

Modules, one job each:

- :mod:`.storage`: where a bag's storage file is, whether it was closed (:func:`needs_recovery`),
  :class:`RepairError`, the sqlite3 topics table;
- :mod:`.mcap_scan`: the tolerant MCAP scan that stops at the first incomplete record (records read
  and written by the ``mcap`` package);
- :mod:`.crashed`: :class:`CrashedBag`, the reader of a bag that was not closed;
- :mod:`.repairer`: :func:`repair`, which rewrites the index (MCAP summary and footer, sqlite3
  checkpoint) and ``metadata.yaml``, so that every rosbag2 reader reads the bag again;
- :mod:`.qos`: rosbag2 QoS profiles, parsed and dumped.

Command line: ``python -m hsehv_analysis.repair BAG...`` (exit 2 with one line for a bag it cannot
repair).
"""

from hsehv_analysis.recordings.repair.crashed import CrashedBag
from hsehv_analysis.recordings.repair.mcap_scan import McapScan, iter_mcap_messages, scan_mcap
from hsehv_analysis.recordings.repair.repairer import RepairResult, TopicCount, metadata_text, repair
from hsehv_analysis.recordings.repair.storage import (
    MAGIC,
    REPAIR_COMMAND,
    RESERVE_NAME,
    RepairError,
    needs_recovery,
    repair_hint,
    sqlite_sidecars,
    storage_file,
    storage_files,
)

__all__ = [
    'MAGIC',
    'REPAIR_COMMAND',
    'RESERVE_NAME',
    'CrashedBag',
    'McapScan',
    'RepairError',
    'RepairResult',
    'TopicCount',
    'iter_mcap_messages',
    'metadata_text',
    'needs_recovery',
    'repair',
    'repair_hint',
    'scan_mcap',
    'sqlite_sidecars',
    'storage_file',
    'storage_files',
]
