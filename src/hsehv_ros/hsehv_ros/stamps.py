"""``builtin_interfaces/Time`` from and to seconds, always through integer nanoseconds.

Splitting float seconds into sec and nanosec separately can round the fraction up to 1e9 ns or step
back a second; going through one integer nanosecond count cannot.
"""

from __future__ import annotations

from builtin_interfaces.msg import Time

NS_PER_S = 1_000_000_000


def from_ns(ns: int) -> Time:
    """The stamp of ``ns`` integer nanoseconds (negative values are clamped to 0)."""
    sec, nanosec = divmod(max(0, int(ns)), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def to_ns(stamp: Time) -> int:
    """Integer nanoseconds of a stamp."""
    return stamp.sec * NS_PER_S + stamp.nanosec
