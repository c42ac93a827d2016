"""Recording simulation runs for ROS 2 tools (Foxglove Studio, RViz 2, ``ros2 bag``).

:func:`write_rosbag` writes a :class:`~formation_control.sim.simulator.SimResult` as a
rosbag2 directory with one MCAP file of stock ROS 2 messages; see
:mod:`formation_control.record.rosbag` for the topics. Needs the optional ``rosbags``
dependency (``pip install 'formation-control[record]'``).
"""

from typing import Any

__all__ = ["write_rosbag"]


def __getattr__(name: str) -> Any:
    # loaded on first use: the runtime's wire format needs only record.distro and
    # record.messages, and a robot process must not load the simulator behind the writer
    if name == "write_rosbag":
        from formation_control.record.rosbag import write_rosbag

        return write_rosbag
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
