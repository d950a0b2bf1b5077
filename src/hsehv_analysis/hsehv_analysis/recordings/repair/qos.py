"""rosbag2 QoS profiles: read from a bag's ``offered_qos_profiles`` text, written into ``metadata.yaml``.

Small and on rosbags' public types (:class:`rosbags.interfaces.Qos`), so that the repairer does not
lean on rosbags' internal metadata helpers. The dump is rosbag2's version 9 form (names in lower case).
"""

from __future__ import annotations

from enum import Enum
from typing import Any, TypeVar

import yaml
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

_E = TypeVar('_E', bound=Enum)


def _enum(kind: type[_E], value: object) -> _E:
    """The member ``value`` names (rosbag2 >= 9) or numbers (older); UNKNOWN if neither."""
    try:
        if isinstance(value, int):
            return kind(value)
        return kind.__members__[str(value).upper()]
    except (KeyError, ValueError):
        return kind['UNKNOWN']


def _time(item: dict[str, Any]) -> QosTime:
    return QosTime(int(item['sec']), int(item['nsec']))


def parse_qos_text(text: str | None) -> list[Qos]:
    """The QoS profiles of a rosbag2 ``offered_qos_profiles`` text; none if it does not parse."""
    if not text:
        return []
    try:
        items = yaml.safe_load(text)
        return [
            Qos(
                _enum(QosHistory, item['history']),
                int(item['depth']),
                _enum(QosReliability, item['reliability']),
                _enum(QosDurability, item['durability']),
                _time(item['deadline']),
                _time(item['lifespan']),
                _enum(QosLiveliness, item['liveliness']),
                _time(item['liveliness_lease_duration']),
                bool(item['avoid_ros_namespace_conventions']),
            )
            for item in items
        ]
    except (yaml.YAMLError, TypeError, KeyError, AttributeError, ValueError):
        return []


def dump_qos(qos: list[Qos]) -> list[dict[str, Any]]:
    """The profiles as rosbag2 version 9 ``metadata.yaml`` writes them (for ``offered_qos_profiles``)."""
    return [
        {
            'history': x.history.name.lower(),
            'depth': x.depth,
            'reliability': x.reliability.name.lower(),
            'durability': x.durability.name.lower(),
            'deadline': {'sec': x.deadline.sec, 'nsec': x.deadline.nsec},
            'lifespan': {'sec': x.lifespan.sec, 'nsec': x.lifespan.nsec},
            'liveliness': x.liveliness.name.lower(),
            'liveliness_lease_duration': {
                'sec': x.liveliness_lease_duration.sec,
                'nsec': x.liveliness_lease_duration.nsec,
            },
            'avoid_ros_namespace_conventions': x.avoid_ros_namespace_conventions,
        }
        for x in qos
    ]
