"""PublisherWatch: a second publisher is said once it is real, not while a dead one is on the books."""

from __future__ import annotations

from hsehv_ros.graph import DDS_LEASE_S, SECOND_PUBLISHER_S, PublisherWatch


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_a_restarted_publisher_is_one_publisher() -> None:
    """rail_profile killed and started again: two on the books until the lease ends (was: warned)."""
    clock = Clock()
    watch = PublisherWatch(clock=clock)
    assert watch.update('/shoe_excitation', 1) == 0
    for _ in range(int(DDS_LEASE_S)):  # the dead one leaves the graph after its lease
        clock.now += 1.0
        assert watch.update('/shoe_excitation', 2) == 0
    clock.now += 1.0
    assert watch.update('/shoe_excitation', 1) == 0


def test_a_second_publisher_that_stays_is_said_once() -> None:
    clock = Clock()
    watch = PublisherWatch(clock=clock)
    said = []
    for _ in range(int(SECOND_PUBLISHER_S) + 10):
        said.append(watch.update('/car/imu', 2))
        clock.now += 1.0
    assert [n for n in said if n] == [2]
    assert watch.update('/car/imu', 3) == 3  # a third one
    assert watch.update('/car/imu', 1) == 0
    clock.now += 1.0
    assert watch.update('/car/imu', 2) == 0  # a new second one: said once it lasts again
    clock.now += SECOND_PUBLISHER_S
    assert watch.update('/car/imu', 2) == 2
