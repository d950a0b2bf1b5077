"""Diagnosis across the runs of one lift (:func:`diagnose_lift`).

One hoistway frame, rail or car/drive causes, joints, modes from all runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hsehv_analysis.diagnosis.modal import Mode, estimate_modes
from hsehv_analysis.diagnosis.options import AXES, HORIZONTAL, DiagnosisOptions
from hsehv_analysis.diagnosis.run import RunDiagnostics
from hsehv_analysis.errors import ConfigError


@dataclass
class RailEvent:
    """Something found at the same hoistway height in both directions."""

    kind: str
    """'event' (weighted pk-pk) or 'jolt'."""
    axis: str
    height_m: float
    """Mean hoistway height of the matched items [m]."""
    spread_m: float
    """Largest distance of a matched item from the mean [m]."""
    n_up: int
    n_down: int
    peak: float
    """Largest pk-pk (events) or high-passed peak (jolts) among the matched items [m/s^2]."""
    runs: list[int]
    """Positions of the runs (in the list given to diagnose_lift) that saw it."""
    snr: float = math.inf
    """Confidence: the smallest signal-to-noise ratio among the matched items [1]."""
    n_runs_passing: int = 0
    """Runs whose travel passes its height; ``len(runs)`` of them agree."""

    @property
    def n_runs(self) -> int:
        """Runs that saw it."""
        return len(self.runs)


@dataclass
class Joint:
    """A rail joint: rail jolts one shoe distance apart (upper shoe first going up)."""

    axis: str
    height_m: float
    """Hoistway height of the joint on the rail [m]."""
    upper_shoe_at_m: float
    lower_shoe_at_m: float
    """Hoistway heights of the height reference when each shoe crossed it [m]."""


@dataclass
class LiftDiagnostics:
    """Diagnosis across the runs of one lift."""

    start_heights: list[float]
    rail_events: list[RailEvent]
    joints: list[Joint]
    warnings: list[str]
    alignment: str
    modes: list[Mode] = field(default_factory=list)
    """Modes fitted to the constant-speed regions of all runs together."""
    matching: list[dict[str, Any]] = field(default_factory=list)
    """Per kind and axis: items, items matched by height, matches expected by chance."""


def _group(
    items: list[tuple[float, int, int, float, float]], tol: float
) -> list[list[tuple[float, int, int, float, float]]]:
    """Group (height, run position, direction, peak, snr) items whose consecutive heights are within tol."""
    items = sorted(items)
    groups: list[list[tuple[float, int, int, float, float]]] = []
    for it in items:
        if groups and it[0] - groups[-1][-1][0] <= tol:
            groups[-1].append(it)
        else:
            groups.append([it])
    return groups


def diagnose_lift(runs: list[RunDiagnostics], options: DiagnosisOptions | None = None) -> LiftDiagnostics:
    """Put runs of one lift into one hoistway frame and classify events and jolts.

    Frame: with ``options.start_heights`` each run starts at the given height; otherwise run 0 starts
    at 0 and every further run where the previous one ended (consecutive runs of one recording, or
    files given in travel order). An event or jolt is rail induced (``cause = 'rail'``) when an item
    of the same kind and axis lies within ``match_tolerance`` of its hoistway height in a run of the
    other direction; car/drive related when runs of the other direction pass that height but show
    nothing there; unknown when no run of the other direction passes it. Sets ``cause`` and
    ``start_height_m`` on the runs.
    """
    options = options or DiagnosisOptions()
    warnings: list[str] = []
    tol = options.match_tolerance
    if options.start_heights is not None:
        if len(options.start_heights) != len(runs):
            msg = f'{len(options.start_heights)} start heights given for {len(runs)} runs'
            raise ConfigError(msg)
        starts = [float(h) for h in options.start_heights]
        alignment = 'start heights given'
    else:
        starts = []
        h = 0.0
        for r in runs:
            starts.append(h)
            h += r.travel_m
        alignment = 'chained: run 0 starts at 0 m, each further run where the previous one ended'
        if len(runs) > 1:
            warnings.append(
                'heights aligned assuming each run starts where the previous one ended '
                '(give the start heights otherwise)'
            )
    for r, s in zip(runs, starts):
        r.start_height_m = s
        for item in (*r.events, *r.jolts):
            item.cause = 'unknown'
    if any(not r.heights_reliable for r in runs):
        warnings.append('some runs have uncertain heights (see their warnings): matching by height may fail')
    modes = _lift_modes(runs, options, warnings)
    ups = [i for i, r in enumerate(runs) if r.direction > 0]
    downs = [i for i, r in enumerate(runs) if r.direction < 0]
    rail: list[RailEvent] = []
    matching: list[dict[str, Any]] = []
    if not ups or not downs:
        warnings.append('rail or car/drive: needs runs in both directions; causes left unknown')
        return LiftDiagnostics(starts, rail, [], warnings, alignment, modes, matching)
    spans = {i: sorted((starts[i], starts[i] + runs[i].travel_m)) for i in range(len(runs))}
    for a, b in ((ups, downs), (downs, ups)):
        for i in a:
            lo, hi = spans[i]
            if not any(min(hi, spans[j][1]) - max(lo, spans[j][0]) > 0.5 * (hi - lo) for j in b):
                warnings.append(
                    f'run {runs[i].index} of {runs[i].source}: runs of the other direction cover '
                    'less than half of its travel; check the start heights'
                )
    for kind in ('event', 'jolt'):
        for axis in AXES:
            items = []
            for pos, r in enumerate(runs):
                seq = r.events if kind == 'event' else r.jolts
                for it in seq:
                    if it.axis == axis:
                        items.append((starts[pos] + it.height_m, pos, r.direction, it))
            counts = {pos: sum(1 for _, p2, _, _ in items if p2 == pos) for pos in range(len(runs))}
            chance = 0.0
            for it_h, _, d, it in items:
                other = [(h2, p2) for h2, p2, d2, _ in items if d2 != d]
                passing = [j for j in (downs if d > 0 else ups) if spans[j][0] <= it_h <= spans[j][1]]
                # items of the other direction per metre near this height, if placed at random
                density = sum(counts[j] / max(spans[j][1] - spans[j][0], 1e-9) for j in passing)
                chance += min(1.0, 2.0 * tol * density)
                if any(abs(h2 - it_h) <= tol for h2, _ in other):
                    it.cause = 'rail'
                else:
                    it.cause = 'car/drive' if passing else 'unknown'
            n_rail = sum(1 for *_, it in items if it.cause == 'rail')
            if items:
                matching.append(
                    {
                        'kind': kind,
                        'axis': axis,
                        'items': len(items),
                        'rail': n_rail,
                        'expected_by_chance': round(chance, 1),
                    }
                )
                if n_rail and chance > 0.3 * n_rail:
                    warnings.append(
                        f'{kind}s {axis}: {n_rail} of {len(items)} matched by height, about '
                        f'{chance:.0f} would match by chance at this density: weak evidence'
                    )
            matched = [
                (h, pos, d, (it.pkpk if kind == 'event' else it.amplitude), it.snr)
                for h, pos, d, it in items
                if it.cause == 'rail'
            ]
            for g in _group(matched, tol):
                hs = np.array([x[0] for x in g])
                n_up = sum(1 for x in g if x[2] > 0)
                n_down = len(g) - n_up
                if not n_up or not n_down:
                    continue
                mean = float(hs.mean())
                passing_all = sum(1 for lo, hi in spans.values() if lo - tol <= mean <= hi + tol)
                rail.append(
                    RailEvent(
                        kind,
                        axis,
                        mean,
                        float(np.max(np.abs(hs - mean))),
                        n_up,
                        n_down,
                        float(max(x[3] for x in g)),
                        sorted({x[1] for x in g}),
                        float(min(x[4] for x in g)),
                        passing_all,
                    )
                )
    # Ranked by severity within each kind (pk-pk events first, then jolts).
    rail.sort(key=lambda e: (e.kind, -e.peak))
    joints: list[Joint] = []
    if options.shoes is not None:
        l1, l2 = options.shoes
        span = l1 + l2
        jolt_rail = sorted((e for e in rail if e.kind == 'jolt'), key=lambda e: e.height_m)
        used: set[int] = set()
        for i, up_e in enumerate(jolt_rail):
            for k, low_e in enumerate(jolt_rail):
                if k in used or i in used or low_e.axis != up_e.axis:
                    continue
                if abs(low_e.height_m - up_e.height_m - span) <= tol:
                    h = 0.5 * ((up_e.height_m + l1) + (low_e.height_m - l2))
                    joints.append(Joint(up_e.axis, h, up_e.height_m, low_e.height_m))
                    used.update((i, k))
        joints.sort(key=lambda j: j.height_m)
    return LiftDiagnostics(starts, rail, joints, warnings, alignment, modes, matching)


def _lift_modes(runs: list[RunDiagnostics], options: DiagnosisOptions, warnings: list[str]) -> list[Mode]:
    """Modes from all runs at one sample rate and one speed (within 5 %), fitted together."""
    usable = [r for r in runs if r.constant_speed and r.sample_rate > 0 and math.isfinite(r.speed_m_s)]
    if len(usable) < 2 or not options.modes:
        return []
    ref = max(usable, key=lambda r: max(v.size for v in r.constant_speed.values()))
    group = [
        r
        for r in usable
        if r.sample_rate == ref.sample_rate and abs(r.speed_m_s - ref.speed_m_s) <= 0.05 * ref.speed_m_s
    ]
    if len(group) < len(usable):
        warnings.append(
            f'modes of the lift: {len(usable) - len(group)} runs at another speed or sample rate left out'
        )
    if len(group) < 2:
        return []
    speed = float(np.mean([r.speed_m_s for r in group]))
    out: list[Mode] = []
    for axis in HORIZONTAL:
        if not all(axis in r.constant_speed for r in group):
            continue
        found, notes = estimate_modes(
            [(r.constant_speed[axis], r.direction) for r in group],
            ref.sample_rate,
            axis=axis,
            speed=speed,
            options=options.modal,
        )
        out += found
        warnings += [f'{n} (lift, {len(group)} runs)' for n in notes]
    return out
