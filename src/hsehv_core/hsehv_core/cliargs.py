"""The command lines' shared pieces (every hsehv package): exit 2 with one line on bad input,
finite and positive number argument types, and the cluster arguments of the Dask commands."""

from __future__ import annotations

import argparse
import math

EXIT_BAD_INPUT = 2
"""Exit status of a command refused for bad input (after one line on stderr)."""
CONNECT_TIMEOUT_S = 20.0
"""How long a command tries to reach a Dask scheduler by default [s] (Dask retries until then)."""


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and exit status 2 (no usage dump)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        """One line and exit 2."""
        self.exit(EXIT_BAD_INPUT, f'{self.prog}: error: {message}\n')


def finite(text: str) -> float:
    """argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        msg = f'not a number: {text[:40]!r}'
        raise argparse.ArgumentTypeError(msg) from None
    if not math.isfinite(value):
        msg = f'must be finite, got {text[:40]!r}'
        raise argparse.ArgumentTypeError(msg)
    return value


def positive(text: str) -> float:
    """argparse type: a finite float above 0."""
    value = finite(text)
    if value <= 0:
        msg = f'must be above 0, got {text[:40]!r}'
        raise argparse.ArgumentTypeError(msg)
    return value


def non_negative(text: str) -> float:
    """argparse type: a finite float at or above 0."""
    value = finite(text)
    if value < 0:
        msg = f'must be >= 0, got {text[:40]!r}'
        raise argparse.ArgumentTypeError(msg)
    return value


def key_value(text: str) -> tuple[str, float]:
    """argparse type: ``KEY=VALUE`` with a finite VALUE, as ``(key, value)``."""
    key, sep, value = text.partition('=')
    if not sep or not key:
        msg = f'expected KEY=VALUE, got {text[:40]!r}'
        raise argparse.ArgumentTypeError(msg)
    return key.strip(), finite(value)


def key_range(text: str) -> tuple[str, tuple[float, float]]:
    """argparse type: ``NAME=LOW:HIGH`` with finite bounds, as ``(name, (low, high))``."""
    name, sep, rng = text.partition('=')
    lo, sep2, hi = rng.partition(':')
    if not (sep and sep2 and name):
        msg = f'expected NAME=LOW:HIGH, got {text[:40]!r}'
        raise argparse.ArgumentTypeError(msg)
    return name.strip(), (finite(lo), finite(hi))


def add_cluster_arguments(p: argparse.ArgumentParser) -> None:
    """``--workers N`` (a local cluster on 127.0.0.1) or ``--scheduler ADDRESS`` (an existing one)."""
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        '--workers',
        type=int,
        metavar='N',
        help='local cluster of N worker processes on 127.0.0.1 '
        '(default: the number of cores; 0: this process, no Dask)',
    )
    where.add_argument(
        '--scheduler', metavar='ADDRESS', help='an existing Dask scheduler, e.g. tcp://host:8786'
    )
    add_connect_timeout(p)


def add_connect_timeout(p: argparse.ArgumentParser) -> None:
    """``--connect-timeout S``: how long to try to reach ``--scheduler`` [s]."""
    p.add_argument(
        '--connect-timeout',
        type=positive,
        default=CONNECT_TIMEOUT_S,
        metavar='S',
        help=f'seconds to try to reach --scheduler (default {CONNECT_TIMEOUT_S:g})',
    )
