"""
Bags without ROS.

Open a recorded run, and the QoS records a bag stores for the contract's topics. The what-if
replay, the player and the analysis share these; nothing here imports rclpy, so an offline tool
runs where no ROS graph (or no ROS) is.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .contract import QOS_PROFILES
from .core.params.errors import AsrcError

__all__ = ['BagError', 'require_finished', 'open_bag', 'rosbags_qos']


class BagError(AsrcError):
    """A bag that cannot be read or analysed; the message says why."""


def require_finished(bag: Path) -> None:
    """Raise :class:`BagError` if ``bag`` is missing, or a directory without metadata.yaml."""
    if not bag.exists():
        raise BagError(f'{bag}: no such bag')
    if bag.is_dir() and not (bag / 'metadata.yaml').is_file():
        hint = '; its recorder was killed? try asrc_recover' if any(bag.glob('*.mcap')) else ''
        raise BagError(f'{bag}: no metadata.yaml, not a finished bag{hint}')


def open_bag(bag: Path, prog: str) -> Any:
    """
    Return an opened rosbags ``AnyReader`` of the rosbag2 bag ``bag`` (close it when done).

    Raises
    ------
    BagError
        ``bag`` is missing, unfinished, not a bag, a ROS 1 bag or empty.
    """
    from rosbags.highlevel import AnyReader

    require_finished(bag)
    if bag.suffix == '.bag':
        raise BagError(f'{bag}: a ROS 1 bag; {prog} reads rosbag2 bags (CDR)')
    try:
        reader = AnyReader([bag])
        reader.open()
    except Exception as exc:  # rosbags raises several types for a non-bag
        raise BagError(f'{bag}: not a readable bag ({exc})') from None
    if not reader.message_count:
        reader.close()
        raise BagError(f'{bag}: has no messages')
    return reader


def rosbags_qos(kind: str):
    """Return the rosbags ``Qos`` record of the contract's QoS ``kind``.

    As metadata.yaml stores it, for ``control``, ``input`` or ``history``: what a node of this
    package offers on it.
    """
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    spec = QOS_PROFILES[kind]
    ns = int(round(spec.lifespan * 1e9))
    return Qos(history=QosHistory.KEEP_LAST, depth=spec.depth,
               reliability=QosReliability.RELIABLE,
               durability=QosDurability.TRANSIENT_LOCAL if spec.transient_local
               else QosDurability.VOLATILE,
               deadline=QosTime(0, 0), lifespan=QosTime(ns // 1_000_000_000, ns % 1_000_000_000),
               liveliness=QosLiveliness.SYSTEM_DEFAULT, liveliness_lease_duration=QosTime(0, 0),
               avoid_ros_namespace_conventions=False)
