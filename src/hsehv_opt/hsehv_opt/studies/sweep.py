"""Design sweeps of the true model, in chunks on Dask: a full grid or a Latin hypercube of (k, c, L),
each design at every load.

``python -m hsehv_opt sweep --grid k=LO:HI:N c=LO:HI:N L=LO:HI:N [--loads 0,800,1600] --out TABLE``
``python -m hsehv_opt sweep --lhs N [--seed S] [--bounds k=LO:HI c=LO:HI L=LO:HI] --out TABLE``

The true model is :class:`hsehv_opt.objectives.TrueModel` (the vectorised precise integration of
``hsehv_sim`` for ``paper_pp``, the closed-form steady state for ``steady_pp``, whole trips for the ISO
objectives). Every design's value depends on that design only, so a chunk evaluated on a worker gives
the same bits as the same design evaluated here: the table is identical locally and on any cluster
with the same software.

Table (Parquet or CSV by the extension), one row per (design, load), designs in grid order (k slowest)
or LHS order, loads fastest: ``k_n_m``, ``c_n_s_m``, ``L_m``, ``load_kg``, ``d1_<objective>_m_s2``,
``f1_hz``, ``f2_hz`` (eq 17 at that load), ``feasible`` (eq 21 at the rated load).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hsehv_core.cliargs import CONNECT_TIMEOUT_S, EXIT_BAD_INPUT, OneLineParser, add_cluster_arguments
from hsehv_core.cluster import dask_client as project_client
from hsehv_core.tables import table_format, write_arrow_table
from hsehv_opt.config import OptimiserConfig
from hsehv_opt.errors import InvalidInputError, OptimiserError
from hsehv_opt.objectives import (
    OBJECTIVES,
    SimulationSettings,
    TrueModel,
    frequency_constraints,
    natural_frequencies,
)
from hsehv_opt.sampling import latin_hypercube
from hsehv_opt.space import VARIABLES, DesignSpace

#: Rows per Dask task at most (one call of the vectorised simulator).
CHUNK = 4096
#: Refused above this many (design, load) rows (about 60 bytes of memory each, twice over).
MAX_ROWS = 20_000_000


# ---------------------------------------------------------------------------------------------
# Designs


def parse_ranges(specs: Sequence[str], *, counts: bool) -> dict[str, tuple[float, float, int]]:
    """Parse ``k=LO:HI:N`` (``counts``) or ``k=LO:HI`` items, or ``k=V`` (one value), per variable."""
    out: dict[str, tuple[float, float, int]] = {}
    for spec in specs:
        name, sep, rest = spec.partition('=')
        name = name.strip()
        if not sep or name not in VARIABLES:
            form = 'NAME=LO:HI:N' if counts else 'NAME=LO:HI'
            msg = f'{spec!r}: expected {form} with NAME one of {", ".join(VARIABLES)}'
            raise InvalidInputError(msg)
        if name in out:
            msg = f'{name} given twice'
            raise InvalidInputError(msg)
        parts = rest.split(':')
        try:
            if len(parts) == 1:
                lo = hi = float(parts[0])
                n = 1
            elif len(parts) == 2 and not counts:
                lo, hi, n = float(parts[0]), float(parts[1]), 0
            elif len(parts) == 3 and counts:
                lo, hi = float(parts[0]), float(parts[1])
                n = int(parts[2])
            else:
                raise ValueError
        except ValueError:
            msg = f'{spec!r}: expected {name}=LO:HI{":N" if counts else ""} or {name}=VALUE (numbers)'
            raise InvalidInputError(msg) from None
        if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
            msg = f'{spec!r}: LO and HI must be finite with LO <= HI'
            raise InvalidInputError(msg)
        if counts and (n < 1 or (n == 1 and hi != lo)):
            msg = f'{spec!r}: N must be >= 1 (N = 1 only with LO = HI)'
            raise InvalidInputError(msg)
        out[name] = (lo, hi, n)
    return out


def grid_designs(ranges: dict[str, tuple[float, float, int]]) -> np.ndarray:
    """Full-factorial designs (n, 3) [k, c, L], k varying slowest; every variable must be given."""
    missing = [v for v in VARIABLES if v not in ranges]
    if missing:
        msg = f'--grid needs {", ".join(missing)} too (NAME=LO:HI:N or NAME=VALUE)'
        raise InvalidInputError(msg)
    axes = [
        np.linspace(lo, hi, n) if n > 1 else np.array([lo]) for lo, hi, n in (ranges[v] for v in VARIABLES)
    ]
    _check_size(math.prod(a.size for a in axes))
    return np.stack(np.meshgrid(*axes, indexing='ij'), axis=-1).reshape(-1, 3)


def lhs_designs(space: DesignSpace, n: int, seed: int) -> np.ndarray:
    """``n`` Latin hypercube designs in the space (the optimiser's seeded sampler)."""
    _check_size(n)
    return latin_hypercube(space, n, seed)


def _check_size(n: int, loads: int = 1) -> None:
    if n * loads > MAX_ROWS:
        msg = f'{n} designs x {loads} loads = {n * loads} rows: more than {MAX_ROWS}; sweep in parts'
        raise InvalidInputError(msg)


# ---------------------------------------------------------------------------------------------
# Evaluation


def evaluate_chunk(
    space: DesignSpace, objective: str, settings: SimulationSettings, x: np.ndarray, load: np.ndarray
) -> np.ndarray:
    """d1 [m/s^2] of designs ``x`` (n, 3) at loads (n,) by the true model: the task of one worker."""
    return TrueModel(space, objective, settings).d1(x, load)


def chunk_bounds(n: int, chunk: int) -> list[tuple[int, int]]:
    """Row ranges [lo, hi) of at most ``chunk`` rows."""
    return [(lo, min(lo + chunk, n)) for lo in range(0, n, chunk)]


def auto_chunk(rows: int, client: Any = None) -> int:
    """Rows per task: CHUNK, or fewer so that every worker gets at least four tasks."""
    workers = len(client.scheduler_info(n_workers=-1).get('workers', {})) if client is not None else 1
    return max(1, min(CHUNK, -(-rows // (4 * max(1, workers)))))


def evaluate(
    space: DesignSpace,
    objective: str,
    settings: SimulationSettings,
    x: np.ndarray,
    load: np.ndarray,
    *,
    client: Any = None,
    chunk: int | None = None,
    progress: bool = False,
) -> np.ndarray:
    """d1 of every row, ``chunk`` rows per task (None: :func:`auto_chunk`) on ``client`` (None: here,
    the same chunks in turn; the values do not depend on the chunks)."""
    x = np.asarray(x, float)
    load = np.broadcast_to(np.asarray(load, float), (len(x),))
    bounds = chunk_bounds(len(x), max(1, int(chunk or auto_chunk(len(x), client))))
    out = np.empty(len(x))
    bar = _Bar(len(x), enabled=progress)
    if client is None:
        for lo, hi in bounds:
            out[lo:hi] = evaluate_chunk(space, objective, settings, x[lo:hi], load[lo:hi])
            bar.add(hi - lo)
        return out
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    futures = {}
    for lo, hi in bounds:
        f = client.submit(
            evaluate_chunk, space, objective, settings, x[lo:hi].copy(), load[lo:hi].copy(), pure=False
        )
        futures[f.key] = (f, lo, hi)
    for f in as_completed([f for f, _, _ in futures.values()]):
        _, lo, hi = futures.pop(f.key)
        try:
            out[lo:hi] = f.result()
        except KilledWorker as err:
            msg = (
                f'rows {lo}-{hi - 1} killed {err.allowed_failures + 1} workers (retried each time); '
                'no table written'
            )
            raise ClusterError(msg) from None
        bar.add(hi - lo)
        f.release()
    return out


class ClusterError(OptimiserError):
    """The cluster could not evaluate a chunk (its workers died on it, or the scheduler was lost)."""


class _Bar:
    def __init__(self, total: int, *, enabled: bool) -> None:
        self.total, self.done, self.enabled = total, 0, enabled and total > 0
        self.t0 = self.last = time.perf_counter()

    def add(self, n: int) -> None:
        self.done += n
        now = time.perf_counter()
        if self.enabled and (now - self.last > 5.0 or self.done == self.total):
            self.last = now
            rate = self.done / max(now - self.t0, 1e-9)
            print(
                f'[{now - self.t0:7.1f} s] {self.done}/{self.total} rows, {rate:.0f} rows/s',
                file=sys.stderr,
                flush=True,
            )


@dataclass
class SweepResult:
    """Rows of a sweep (one per design and load)."""

    x: np.ndarray
    """Designs (rows, 3) [k N/m, c N s/m, L m]."""
    load: np.ndarray
    """Passenger load [kg]."""
    d1: np.ndarray
    """The objective [m/s^2]."""
    f1: np.ndarray
    """First natural frequency by eq 17 at that load [Hz]."""
    f2: np.ndarray
    """Second natural frequency by eq 17 at that load [Hz]."""
    feasible: np.ndarray
    """Eq 21 at the rated load (both frequencies above the minimum)."""
    objective: str
    wall_s: float

    def columns(self) -> dict[str, np.ndarray]:
        """Column name -> values, as in the table."""
        return {
            'k_n_m': self.x[:, 0],
            'c_n_s_m': self.x[:, 1],
            'L_m': self.x[:, 2],
            'load_kg': self.load,
            f'd1_{self.objective}_m_s2': self.d1,
            'f1_hz': self.f1,
            'f2_hz': self.f2,
            'feasible': self.feasible,
        }


def sweep(
    designs: np.ndarray,
    loads: Sequence[float],
    config: OptimiserConfig | None = None,
    *,
    client: Any = None,
    chunk: int | None = None,
    progress: bool = False,
) -> SweepResult:
    """Evaluate every design at every load by the true model of ``config`` (default config)."""
    cfg = config or OptimiserConfig()
    space = cfg.space()
    designs = np.atleast_2d(np.asarray(designs, float))
    loads_arr = np.asarray(list(loads), float)
    if loads_arr.size == 0 or not np.all(np.isfinite(loads_arr)) or np.any(loads_arr < 0):
        msg = 'loads must be finite numbers >= 0 [kg]'
        raise InvalidInputError(msg)
    _check_size(len(designs), loads_arr.size)
    if np.any(designs[:, 0] <= 0) or np.any(designs[:, 1] < 0) or np.any(designs[:, 2] <= space.fixed.l2):
        msg = f'designs need k > 0, c >= 0 and L > l2 = {space.fixed.l2} m'
        raise InvalidInputError(msg)
    t0 = time.perf_counter()
    x = np.repeat(designs, loads_arr.size, axis=0)
    load = np.tile(loads_arr, len(designs))
    d1 = evaluate(
        space, cfg.objective, cfg.simulation(), x, load, client=client, chunk=chunk, progress=progress
    )
    f1, f2 = natural_frequencies(x, space, load=load, coupled=cfg.coupled_frequencies)
    feasible = np.all(
        frequency_constraints(x, space, threshold=cfg.min_frequency, coupled=cfg.coupled_frequencies) <= 0.0,
        axis=1,
    )
    return SweepResult(x, load, d1, f1, f2, feasible, cfg.objective, time.perf_counter() - t0)


def write_sweep(result: SweepResult, path: Path | str) -> None:
    """Write the sweep table atomically: Parquet (.parquet/.pq) or CSV (.csv)."""
    import pyarrow as pa

    path = Path(path)
    _table_format(path)
    table = pa.table(result.columns())
    table = table.replace_schema_metadata({'objective': result.objective})
    write_arrow_table(table, path)


def _table_format(path: Path) -> str:
    """ "parquet" or "csv" (:func:`hsehv_core.tables.table_format`), InvalidInputError otherwise."""
    try:
        return table_format(path)
    except ValueError as err:
        raise InvalidInputError(str(err)) from None


# ---------------------------------------------------------------------------------------------
# The cluster


@contextlib.contextmanager
def dask_client(
    scheduler: str | None = None, workers: int | None = None, *, connect_timeout_s: float = CONNECT_TIMEOUT_S
) -> Iterator[Any]:
    """A ``distributed.Client`` to ``scheduler``, or to a new LocalCluster of ``workers`` processes
    (default: the number of cores) on 127.0.0.1 only; ``workers == 0``: None (here). The project's
    one cluster helper (:func:`hsehv_core.cluster.dask_client`), with its errors as ClusterError."""
    with contextlib.ExitStack() as stack:
        try:
            client = stack.enter_context(
                project_client(scheduler, workers, connect_timeout_s=connect_timeout_s)
            )
        except ConnectionError as err:
            raise ClusterError(str(err)) from None
        yield client


# ---------------------------------------------------------------------------------------------
# Command line


def parser() -> argparse.ArgumentParser:
    """Return the parser of ``python -m hsehv_opt sweep``."""
    p = OneLineParser(
        prog='python -m hsehv_opt sweep',
        description='Evaluate the true model over a grid or a Latin hypercube of designs, on Dask.',
    )
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument(
        '--grid',
        nargs='+',
        metavar='NAME=LO:HI:N',
        help='full grid: k=LO:HI:N c=LO:HI:N L=LO:HI:N [N/m, N s/m, m] (NAME=VALUE: fixed)',
    )
    what.add_argument('--lhs', type=int, metavar='N', help='N Latin hypercube designs in --bounds')
    p.add_argument(
        '--bounds', nargs='+', metavar='NAME=LO:HI', help="LHS bounds (default: the config's lower and upper)"
    )
    p.add_argument('--seed', type=int, help="LHS seed (default: the config's)")
    p.add_argument('--loads', default='0', help='passenger loads [kg], comma separated (default 0)')
    p.add_argument('--out', required=True, metavar='TABLE', help='.parquet/.pq or .csv')
    add_cluster_arguments(p)
    p.add_argument(
        '--chunk', type=int, help=f'rows per task (default: {CHUNK}, or fewer for four tasks per worker)'
    )
    p.add_argument('--config', help='optimiser YAML (car, rail, objective settings)')
    p.add_argument('--objective', choices=OBJECTIVES, help="d1 definition (default: the config's)")
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``python -m hsehv_opt sweep``; 2 with one line on bad input."""
    args = parser().parse_args(argv)
    prog = 'hsehv_opt sweep'
    try:
        from hsehv_opt.config import load_config

        cfg = load_config(args.config) if args.config else load_config()
        if args.objective:
            cfg = cfg.replace(objective=args.objective)
        if args.seed is not None:
            cfg = cfg.replace(seed=args.seed)
        out = Path(args.out)
        _table_format(out)
        if out.exists() and not out.is_file():
            raise InvalidInputError(f'{out}: exists and is not a regular file')
        if not out.absolute().parent.is_dir() or not os.access(out.absolute().parent, os.W_OK):
            raise InvalidInputError(
                f'{out}: folder {out.absolute().parent} does not exist or is not writable'
            )
        if args.chunk is not None and args.chunk < 1:
            raise InvalidInputError(f'--chunk must be >= 1, got {args.chunk}')
        if args.workers is not None and args.workers < 0:
            raise InvalidInputError(f'--workers must be >= 0, got {args.workers}')
        try:
            loads = [float(v) for v in args.loads.split(',') if v.strip()]
        except ValueError:
            msg = f'--loads: expected numbers separated by commas, got {args.loads!r}'
            raise InvalidInputError(msg) from None
        if args.grid:
            designs = grid_designs(parse_ranges(args.grid, counts=True))
        else:
            if args.lhs < 1:
                raise InvalidInputError(f'--lhs must be >= 1, got {args.lhs}')
            lower, upper = list(cfg.lower), list(cfg.upper)
            for name, (lo, hi, _) in parse_ranges(args.bounds or [], counts=False).items():
                i = VARIABLES.index(name)
                lower[i], upper[i] = lo, hi
            cfg = cfg.replace(lower=tuple(lower), upper=tuple(upper))
            designs = lhs_designs(cfg.space(), args.lhs, cfg.seed)
        _check_size(len(designs), len(loads))
    except (OptimiserError, ValueError) as err:
        print(f'{prog}: error: {err}', file=sys.stderr)
        return EXIT_BAD_INPUT
    t0 = time.perf_counter()
    try:
        with dask_client(args.scheduler, args.workers, connect_timeout_s=args.connect_timeout) as client:
            res = sweep(designs, loads, cfg, client=client, chunk=args.chunk, progress=not args.quiet)
        write_sweep(res, out)
    except (OptimiserError, ValueError, OSError) as err:
        print(f'{prog}: error: {err}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f'{prog}: interrupted; nothing written', file=sys.stderr)
        return 130
    n = len(res.d1)
    print(f'rows       {n} ({len(designs)} designs x {len(loads)} loads), objective {res.objective}')
    print(
        f'd1         min {np.min(res.d1):.6g}, max {np.max(res.d1):.6g} m/s^2; '
        f'{int(np.sum(res.feasible))} feasible rows'
    )
    print(
        f'time       {res.wall_s:.2f} s evaluation ({n / max(res.wall_s, 1e-9):.0f} rows/s), '
        f'{time.perf_counter() - t0:.2f} s with the cluster'
    )
    print(f'table      {out}')
    return 0


__all__ = [
    'ClusterError',
    'SweepResult',
    'auto_chunk',
    'chunk_bounds',
    'dask_client',
    'evaluate',
    'evaluate_chunk',
    'grid_designs',
    'lhs_designs',
    'main',
    'parse_ranges',
    'sweep',
    'write_sweep',
]
