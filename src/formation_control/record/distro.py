"""ROS 2 distros: the message definitions of each (rosbags' typestores) and the QoS
profiles topics are offered with.

Message definitions differ between distros: ``sensor_msgs/msg/Range`` gained a
``variance`` field in Jazzy, so a Range written with Humble's definition does not decode
in a Jazzy or Kilted node, and the other way round. The default is Kilted.
"""

from __future__ import annotations

from functools import cache
from typing import Any, Literal

try:
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )
    from rosbags.typesys import Stores, get_typestore
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "ROS 2 messages need the 'rosbags' package: pip install 'formation-control[record]'"
    ) from exc

__all__ = [
    "DEFAULT_DISTRO",
    "DISTROS",
    "bag_version",
    "check_distro",
    "qos",
    "typestore",
]

DISTROS = {"humble": Stores.ROS2_HUMBLE, "jazzy": Stores.ROS2_JAZZY, "kilted": Stores.ROS2_KILTED}
"""The distros whose message definitions can be written, by name."""
DEFAULT_DISTRO = "kilted"


def check_distro(distro: str) -> str:
    """``distro`` when it names one of :data:`DISTROS`; ValueError (one line) otherwise."""
    if distro not in DISTROS:
        known = ", ".join(sorted(DISTROS))
        raise ValueError(f"unknown ROS 2 distro {distro!r}; expected one of: {known}")
    return distro


@cache
def typestore(distro: str = DEFAULT_DISTRO) -> Any:
    """rosbags' typestore of one ROS 2 distro (``humble``, ``jazzy``, ``kilted``)."""
    return get_typestore(DISTROS[check_distro(distro)])


def bag_version(distro: str) -> Literal[8, 9]:
    """The rosbag2 metadata version that distro's ``ros2 bag`` writes and reads: 8 for
    Humble (QoS enums as numbers), 9 from Jazzy on (QoS enums by name)."""
    return 8 if check_distro(distro) == "humble" else 9


_UNSPECIFIED = QosTime(0, 0)  # RMW_DURATION_UNSPECIFIED: the policy's default (infinite)


def qos(depth: int, *, reliable: bool = True, latched: bool = False) -> Qos:
    """The QoS profile a publisher offers: KEEP_LAST ``depth``; RELIABLE or BEST_EFFORT;
    TRANSIENT_LOCAL when ``latched`` (late subscribers get the last ``depth`` messages,
    as ``/tf_static``), else VOLATILE; automatic liveliness, no deadline or lifespan."""
    return Qos(
        QosHistory.KEEP_LAST,
        depth,
        QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        _UNSPECIFIED,
        _UNSPECIFIED,
        QosLiveliness.AUTOMATIC,
        _UNSPECIFIED,
        False,
    )
