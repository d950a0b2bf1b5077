"""Names and versions of the JSON documents the command lines print (one home for every package).

Every JSON object a command line prints names its schema in a top-level ``"schema"`` key,
``hsehv.<document>/<version>``; the JSON Schema of each is ``docs/schema/hsehv.<document>.schema.json``
(tested against real output). The version goes up when a key is renamed or removed or changes its
meaning; a renamed key stays for one release as a deprecated alias (CHANGELOG.md says which).
"""

from __future__ import annotations

from typing import Any

RIDE = 'hsehv.ride/1'
"""``python -m hsehv_analysis --json``: files, runs, and with ``--diagnose`` the diagnosis."""
DIAGNOSIS = 'hsehv.diagnosis/1'
"""The diagnosis across runs (``diagnostics`` of a ride document)."""
OPTIMISE = 'hsehv.optimise/1'
OPTIMISE_RIDE = 'hsehv.optimise_ride/1'
PAPER_TABLE2 = 'hsehv.table2/1'
EVALUATE = 'hsehv.evaluate/1'
"""``python -m hsehv_opt evaluate``: one design through the simulator."""
COMPARE = 'hsehv.compare/1'
DIRECT = 'hsehv.direct/1'
IDENTIFY = 'hsehv.identify/1'
RIDE_QUALITY = 'hsehv.ride_quality/1'
"""A ``hsehv_msgs/RideQuality`` message as JSON (the demo's ``ride_quality/*.json``)."""
SIM_EVALUATE = 'hsehv.sim_evaluate/1'
"""``python -m hsehv_sim evaluate --json``."""
CONTROL_EVALUATE = 'hsehv.control_evaluate/1'
"""``python -m hsehv_control evaluate --json``: a ride passive and with a controller."""
CONTROL_TUNE = 'hsehv.control_tune/1'
"""``python -m hsehv_control tune --json``: the front of a controller's tuning."""


def tagged(schema: str, doc: dict[str, Any]) -> dict[str, Any]:
    """Return ``doc`` with ``schema`` as its first key."""
    return {'schema': schema, **{k: v for k, v in doc.items() if k != 'schema'}}


__all__ = [
    'COMPARE',
    'CONTROL_EVALUATE',
    'CONTROL_TUNE',
    'DIAGNOSIS',
    'DIRECT',
    'EVALUATE',
    'IDENTIFY',
    'OPTIMISE',
    'OPTIMISE_RIDE',
    'RIDE',
    'RIDE_QUALITY',
    'SIM_EVALUATE',
    'PAPER_TABLE2',
    'tagged',
]
