"""Topic and frame names of the runtime (robots numbered from 0, as ``--id N``)."""

from __future__ import annotations


def odom(i: int) -> str:
    """What robot i reports of itself: its measured pose and encoder velocity."""
    return f"/robot_{i}/odom"


def ground_truth(i: int) -> str:
    """A simulated robot's true pose (simulation only, for scoring a run)."""
    return f"/robot_{i}/ground_truth"


def cmd_vel(i: int) -> str:
    return f"/robot_{i}/cmd_vel"


def sonar(i: int, k: int) -> str:
    """Robot i's k-th range finder (0-based, in the order of the ring's beams)."""
    return f"/robot_{i}/sonar_{k}"


def slot(i: int) -> str:
    """The formation slot the controller steers robot i to."""
    return f"/robot_{i}/slot"


def base_link(i: int) -> str:
    return f"robot_{i}/base_link"


def sonar_frame(i: int, k: int) -> str:
    return f"robot_{i}/sonar_{k}"


TF = "/tf"
WORLD = "map"
