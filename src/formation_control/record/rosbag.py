"""Write a simulation run as a rosbag2 (MCAP storage) of stock ROS 2 messages.

The bag is written with the `rosbags <https://gitlab.com/ternaris/rosbags>`_ library
(``rosbags.rosbag2.Writer`` with the MCAP storage plugin, chunks compressed with zstd);
messages are CDR-serialised with the message definitions of one ROS 2 distro
(``distro``: ``kilted`` by default, or ``jazzy``, ``humble``; rosbags' typestores). The
MCAP file embeds those definitions, so Foxglove opens it directly, and the directory is
a standard rosbag2 bag for that distro's ``ros2 bag info / play``: metadata version 9
for Jazzy and Kilted, 8 for Humble, with the QoS profile each topic is offered with.

Layout: ``out_dir/metadata.yaml`` and ``out_dir/<out_dir name>.mcap``.

Timestamps
----------
Simulation time, starting at 0: sample k is stamped ``result.t[k]`` s after the Unix
epoch (1970-01-01T00:00:00Z), both as the bag's log time and in every ``header.stamp``
(``ns = round(t * 1e9)``). This matches ROS's ``use_sim_time`` convention (``/clock``
starting at 0) and keeps the output byte-for-byte reproducible; Foxglove shows it as
elapsed time from 1970.

Frames
------
``frame_id`` (default ``map``) is the fixed world frame. ``robot_i/base_link`` is robot
i's body centre, x along its heading; ``robot_i/sonar_k`` its k-th range finder, at the
body centre (the readings are distances from there), x along the beam.

Topics (N robots named ``robot_1`` ... ``robot_N``, 1-based; SI units: m, rad, m/s, rad/s)
--------------------------------------------------------------------------------------------
QoS: KEEP_LAST of the depth given, RELIABLE unless said otherwise, VOLATILE unless
"latched" (TRANSIENT_LOCAL: a late subscriber of ``ros2 bag play`` gets the last messages).

``/tf`` -- ``tf2_msgs/msg/TFMessage``, every sample (depth 100).
    One transform per robot, ``frame_id`` -> ``robot_i/base_link``: the true pose
    (``result.xy``, yaw ``result.theta``, z = 0).
``/tf_static`` -- ``tf2_msgs/msg/TFMessage``, once at the first sample (latched, depth 1),
    only with sonars: ``robot_i/base_link`` -> ``robot_i/sonar_k`` for every robot and
    sonar, no translation, yaw = the beam angle (``result.sonar_angles``, else the ring's
    :func:`~formation_control.sim.sensors.beam_angles`).
``/robot_i/odom`` -- ``nav_msgs/msg/Odometry``, every sample (depth 10), when
    ``result.measured_xy`` is set: the pose the controller saw (``measured_xy``, yaw
    ``measured_theta``, or the true heading where that is not recorded), with the pose
    covariance of the noise and sensor models
    (:func:`~formation_control.sim.covariance.pose_covariance`; the 6 x 6 row-major
    matrix over x, y, z, roll, pitch, yaw with the x-y-yaw block filled, the rest 0: a
    planar robot), and the executed velocity (the encoders'; twist covariance 0).
    ``header.frame_id`` = ``frame_id``, ``child_frame_id`` = ``robot_i/base_link``.
``/robot_i/ground_truth`` -- ``nav_msgs/msg/Odometry``, every sample (depth 10).
    True pose and executed velocity (``result.xy``, ``theta``, ``v``, ``omega``);
    covariances 0. Frames as ``/robot_i/odom``.
``/robot_i/cmd_vel`` -- ``geometry_msgs/msg/Twist``, every sample (depth 10).
    The commanded body velocity from the wheel commands: ``linear.x`` =
    (left + right) / 2 (m/s), ``angular.z`` = (right - left) / ``wheel_base`` (rad/s).
``/robot_i/slot`` -- ``geometry_msgs/msg/PoseStamped``, every sample (depth 10).
    The robot's formation slot (virtual robot): position ``result.slot_xy``, z = 0;
    orientation = the formation (leader) heading at that slot, recomputed exactly with
    ``setup.slots``; when that does not reproduce ``result.slot_xy`` (e.g. a hand-made
    result) it falls back to the direction of the slot velocity (finite differences of
    ``slot_xy``), or the robot's own heading where the slot is at rest.
``/robot_i/sonar_k`` -- ``sensor_msgs/msg/Range``, every sample (BEST_EFFORT, depth 5: the
    sensor-data profile), k = 1..S in the order of the beams, only when
    ``result.sonar_ranges`` is set. ``header.frame_id`` = ``robot_i/sonar_k``;
    ``radiation_type`` = ULTRASOUND, ``field_of_view`` = ``cone_deg`` in rad,
    ``min_range`` = 0.02 m, ``max_range`` = the ring's, ``range`` = the reading (float32
    fields: ~1e-7 relative rounding), ``variance`` = the ring's ``noise`` squared
    (Jazzy and later; Humble's Range has no such field).
``/obstacles`` -- ``visualization_msgs/msg/MarkerArray``, at t = 0 and then at 1 Hz
    (latched, depth 1). One marker per obstacle in ``frame_id``
    (:func:`~formation_control.record.markers.obstacle_markers`).
``/formation`` -- ``visualization_msgs/msg/MarkerArray``, at t = 0 and then at 1 Hz
    (latched, depth 1). Per formation group g (``ns`` "formation", ``id`` = g): a
    LINE_STRIP through the group's current slots in the order of
    ``formation.outline_order`` of its offsets, closed with 3 or more slots.
``/footprints`` -- ``visualization_msgs/msg/MarkerArray``, at t = 0 and then at 1 Hz
    (latched, depth 1). Per robot (``ns`` "footprint", ``id`` = i - 1) its footprint in
    ``robot_i/base_link``, frame-locked (it moves with ``/tf``)
    (:func:`~formation_control.record.markers.footprint_markers`).

"1 Hz" means the samples k = 0, s, 2s, ... with s = round(1 s / dt) (s = 20 at
dt = 0.05 s), so each marker topic carries ceil((T + 1) / s) messages.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

try:
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "formation_control.record needs the 'rosbags' package: "
        "pip install 'formation-control[record]'"
    ) from exc

from formation_control.model.state import FleetState
from formation_control.outputs import atomic
from formation_control.record import markers
from formation_control.record.distro import DEFAULT_DISTRO, bag_version, check_distro, qos
from formation_control.record.messages import Messages
from formation_control.sim.covariance import pose_covariance
from formation_control.sim.sensors import beam_angles
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult

__all__ = ["MARKER_PERIOD", "SONAR_MIN_RANGE", "TOPIC_QOS", "write_rosbag"]

Array = NDArray[np.float64]

MARKER_PERIOD = 1.0
"""Period of the ``/obstacles``, ``/formation`` and ``/footprints`` marker arrays, s."""
SONAR_MIN_RANGE = 0.02
"""``min_range`` of the ``sensor_msgs/msg/Range`` messages, m."""

TOPIC_QOS = {
    "tf": qos(100),
    "tf_static": qos(1, latched=True),
    "state": qos(10),  # odom, ground_truth, cmd_vel, slot
    "sonar": qos(5, reliable=False),
    "markers": qos(1, latched=True),
}
"""The QoS profile each kind of topic is offered with (see the module docstring)."""

_NS = 1_000_000_000
_COV_INDEX = np.array([0, 1, 5])  # x, y, yaw among (x, y, z, roll, pitch, yaw)


def write_rosbag(
    out_dir: str | Path,
    setup: Setup,
    result: SimResult,
    *,
    frame_id: str = "map",
    distro: str = DEFAULT_DISTRO,
) -> Path:
    """Write ``result`` (a run of ``setup``) as a rosbag2 directory with one MCAP file.

    Parameters
    ----------
    out_dir : the bag directory to create (parents are created); an existing *empty*
        directory is reused.
    setup : the set-up that produced ``result`` (robot footprint and wheel base, offsets
        and groups, obstacles, sonar ring, noise and sensor models).
    result : the recorded run; its N must equal ``setup.n``.
    frame_id : the fixed world frame of every pose, slot and marker.
    distro : the ROS 2 distro whose message definitions are written: ``kilted``
        (default), ``jazzy`` or ``humble``.

    Returns
    -------
    The bag directory ``out_dir`` as a ``Path``; the MCAP file is
    ``out_dir / (out_dir.name + ".mcap")``. Topics, frames, message types, QoS, units and
    the timestamp convention (simulation time from 0 s) are in the module docstring.

    Raises
    ------
    ValueError
        ``distro`` is not one of those; ``out_dir`` exists and is a file or a non-empty
        directory (nothing is overwritten); ``result`` does not match ``setup`` (robot
        count, array shapes); ``result.t`` is not finite, >= 0 and strictly increasing;
        or ``result`` has sonar readings but ``setup.sensors.sonar`` is None or has
        another count.
    """
    check_distro(distro)
    out = Path(out_dir)
    _check(setup, result)
    _prepare_dir(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic.replacing_dir(out) as building:  # renamed onto out once complete
        writer = Writer(building, version=bag_version(distro), storage_plugin=StoragePlugin.MCAP)
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        writer.set_custom_data("formation_control.setup", setup.name)
        writer.set_custom_data("formation_control.time_base", "simulation time from 0 s")
        writer.set_custom_data("formation_control.ros_distro", distro)
        try:
            with writer:
                _Recording(writer, Messages(distro), setup, result, frame_id).write()
        except BaseException:
            shutil.rmtree(building, ignore_errors=True)  # no half-written bag is left
            raise
    return out


class _Recording:
    """The connections of one bag and the loop over its samples."""

    def __init__(
        self, writer: Writer, m: Messages, setup: Setup, result: SimResult, frame_id: str
    ) -> None:
        self.writer = writer
        self.m = m
        self.setup = setup
        self.result = result
        self.world = frame_id
        self.names = [f"robot_{i + 1}" for i in range(setup.n)]
        self.base = [f"{name}/base_link" for name in self.names]
        ranges = result.sonar_ranges
        self.n_sonar = 0 if ranges is None else int(ranges.shape[2])

    def _conn(self, topic: str, msgtype: str, kind: str) -> Any:
        return self.writer.add_connection(
            topic,
            msgtype,
            typestore=self.m.store,
            offered_qos_profiles=[TOPIC_QOS[kind]],
        )

    def write(self) -> None:
        setup, result, m, world = self.setup, self.result, self.m, self.world
        n, nt, ser = setup.n, len(result.t), m.serialize
        t_ns = [int(x) for x in np.rint(np.asarray(result.t, dtype=np.float64) * _NS)]
        step = _marker_step(result.t)

        odom_t, tf_t = "nav_msgs/msg/Odometry", "tf2_msgs/msg/TFMessage"
        array_t = "visualization_msgs/msg/MarkerArray"
        c_tf = self._conn("/tf", tf_t, "tf")
        c_static = self._conn("/tf_static", tf_t, "tf_static") if self.n_sonar else None
        c_obst = self._conn("/obstacles", array_t, "markers")
        c_form = self._conn("/formation", array_t, "markers")
        c_foot = self._conn("/footprints", array_t, "markers")
        measured = result.measured_xy is not None
        per_robot = []
        for name in self.names:
            per_robot.append(
                (
                    self._conn(f"/{name}/odom", odom_t, "state") if measured else None,
                    self._conn(f"/{name}/ground_truth", odom_t, "state"),
                    self._conn(f"/{name}/cmd_vel", "geometry_msgs/msg/Twist", "state"),
                    self._conn(f"/{name}/slot", "geometry_msgs/msg/PoseStamped", "state"),
                    [
                        self._conn(f"/{name}/sonar_{s + 1}", "sensor_msgs/msg/Range", "sonar")
                        for s in range(self.n_sonar)
                    ],
                )
            )

        xy, theta = result.xy.tolist(), result.theta.tolist()
        v, omega = result.v.tolist(), result.omega.tolist()
        slot = result.slot_xy.tolist()
        cmd_v = ((result.left + result.right) / 2.0).tolist()
        cmd_w = ((result.right - result.left) / setup.robot.wheel_base).tolist()
        slot_heading = _slot_heading(setup, result).tolist()
        meas_xy, meas_th, cov = self._measured()
        sonar = setup.sensors.sonar
        range_list = [] if result.sonar_ranges is None else result.sonar_ranges.tolist()
        fov = 0.0 if sonar is None else math.radians(sonar.cone_deg)
        max_range = 0.0 if sonar is None else float(sonar.max_range)
        variance = 0.0 if sonar is None else float(sonar.noise) ** 2
        groups = markers.outlines(setup)
        zeros36 = np.zeros(36)

        if c_static is not None:
            self.writer.write(c_static, t_ns[0], ser(self._static_tf(t_ns[0])))
        for k in range(nt):
            ts = t_ns[k]
            if k % step == 0:
                header = m.header(ts, world)
                obst = m.marker_array(markers.obstacle_markers(m, setup.obstacles, header))
                self.writer.write(c_obst, ts, ser(obst))
                form = m.marker_array(markers.formation_markers(m, groups, slot[k], header))
                self.writer.write(c_form, ts, ser(form))
                foot = markers.footprint_markers(m, setup.robot, self.base, ts)
                self.writer.write(c_foot, ts, ser(m.marker_array(foot)))
            tf = [
                m.transform(ts, world, self.base[i], xy[k][i][0], xy[k][i][1], theta[k][i])
                for i in range(n)
            ]
            self.writer.write(c_tf, ts, ser(m.tf(tf)))
            head = m.header(ts, world)
            for i, (c_odom, c_truth, c_cmd, c_slot, c_sonar) in enumerate(per_robot):
                twist = m.twist(v[k][i], omega[k][i])
                if c_odom is not None:
                    pose = m.pose(meas_xy[k][i][0], meas_xy[k][i][1], meas_th[k][i])
                    odom = m.odometry(head, self.base[i], pose, twist, cov[k, i])
                    self.writer.write(c_odom, ts, ser(odom))
                pose = m.pose(xy[k][i][0], xy[k][i][1], theta[k][i])
                truth = m.odometry(head, self.base[i], pose, twist, zeros36)
                self.writer.write(c_truth, ts, ser(truth))
                self.writer.write(c_cmd, ts, ser(m.twist(cmd_v[k][i], cmd_w[k][i])))
                target = m.types["geometry_msgs/msg/PoseStamped"](
                    header=head, pose=m.pose(slot[k][i][0], slot[k][i][1], slot_heading[k][i])
                )
                self.writer.write(c_slot, ts, ser(target))
                for s, c_range in enumerate(c_sonar):
                    frame = f"{self.names[i]}/sonar_{s + 1}"
                    reading = m.range(
                        m.header(ts, frame),
                        range_list[k][i][s],
                        fov,
                        SONAR_MIN_RANGE,
                        max_range,
                        variance,
                    )
                    self.writer.write(c_range, ts, ser(reading))

    def _measured(self) -> tuple[list[Any], list[Any], Array]:
        """The measured poses (as lists) and their (T+1, N, 36) pose covariances."""
        result = self.result
        if result.measured_xy is None:
            return [], [], np.zeros((0, 0, 36))
        mxy = np.asarray(result.measured_xy, dtype=np.float64)
        mth = result.measured_theta if result.measured_theta is not None else result.theta
        mth = np.asarray(mth, dtype=np.float64)
        dt = float(result.t[1] - result.t[0]) if len(result.t) > 1 else 0.0
        p3 = pose_covariance(self.setup, mxy, mth, result.v, result.omega, dt)
        cov = np.zeros(p3.shape[:2] + (6, 6))
        cov[..., _COV_INDEX[:, None], _COV_INDEX[None, :]] = p3
        return mxy.tolist(), mth.tolist(), cov.reshape(p3.shape[:2] + (36,))

    def _static_tf(self, ts: int) -> Any:
        """base_link -> sonar_k of every robot (the mount poses of the ring)."""
        result, ring = self.result, self.setup.sensors.sonar
        if result.sonar_angles is not None:
            angles = np.asarray(result.sonar_angles, dtype=np.float64).tolist()
        else:
            assert ring is not None  # _check: sonar readings need a ring
            angles = beam_angles(ring).tolist()
        return self.m.tf(
            [
                self.m.transform(ts, self.base[i], f"{name}/sonar_{s + 1}", 0.0, 0.0, a)
                for i, name in enumerate(self.names)
                for s, a in enumerate(angles)
            ]
        )


# ----------------------------------------------------------------------------- checks


def _check(setup: Setup, result: SimResult) -> tuple[int, int]:
    """Validate ``result`` against ``setup``; return (N, T+1)."""
    t = np.asarray(result.t, dtype=np.float64)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"write_rosbag: result.t must be a non-empty 1-D array, got {t.shape}")
    if not np.all(np.isfinite(t)) or t[0] < 0 or np.any(np.diff(t) <= 0):
        raise ValueError("write_rosbag: result.t must be finite, >= 0 and strictly increasing")
    nt, n = t.size, setup.n
    expected = {
        "xy": (nt, n, 2),
        "theta": (nt, n),
        "v": (nt, n),
        "omega": (nt, n),
        "left": (nt, n),
        "right": (nt, n),
        "slot_xy": (nt, n, 2),
        "measured_xy": (nt, n, 2),
        "measured_theta": (nt, n),
    }
    for name, shape in expected.items():
        if getattr(result, name) is None and name.startswith("measured_"):
            continue  # optional: no /robot_i/odom without them
        got = np.shape(getattr(result, name))
        if got != shape:
            raise ValueError(
                f"write_rosbag: result.{name} has shape {got}, expected {shape} "
                f"(T+1 = {nt} samples, N = setup.n = {n} robots)"
            )
    if result.sonar_ranges is not None:
        s = np.shape(result.sonar_ranges)
        if len(s) != 3 or s[:2] != (nt, n):
            raise ValueError(
                f"write_rosbag: result.sonar_ranges has shape {s}, expected ({nt}, {n}, S)"
            )
        sonar = setup.sensors.sonar
        if sonar is None:
            raise ValueError(
                "write_rosbag: result has sonar_ranges but setup.sensors.sonar is None "
                "(field of view and max range come from the SonarRing)"
            )
        if sonar.count != s[2]:
            raise ValueError(
                f"write_rosbag: result has {s[2]} sonars per robot, "
                f"setup.sensors.sonar.count is {sonar.count}"
            )
        if result.sonar_angles is not None and np.shape(result.sonar_angles) != (s[2],):
            raise ValueError(
                f"write_rosbag: result.sonar_angles has shape {np.shape(result.sonar_angles)}, "
                f"expected ({s[2]},)"
            )
    return n, nt


def _prepare_dir(out: Path) -> None:
    """Refuse to overwrite; an existing empty directory is removed so rosbags can create it
    (``rosbags.rosbag2.Writer`` only creates new bag directories)."""
    if out.is_dir():
        if any(out.iterdir()):
            raise ValueError(
                f"write_rosbag: {out} exists and is not empty; refusing to overwrite it"
            )
        out.rmdir()
    elif out.exists():
        raise ValueError(f"write_rosbag: {out} exists and is not a directory")


def _marker_step(t: Array) -> int:
    """Samples between two marker publications (MARKER_PERIOD / dt, at least 1)."""
    if len(t) < 2:
        return 1
    dt = float(t[1] - t[0])
    return max(1, int(round(MARKER_PERIOD / dt)))


# ------------------------------------------------------------------------------- poses


def _slot_heading(setup: Setup, result: SimResult) -> Array:
    """(T+1, N) formation heading at each slot, rad (see the module docstring)."""
    nt, n = result.theta.shape
    if setup.leaders and np.all((setup.group >= 0) & (setup.group < len(setup.leaders))):
        heading = np.empty((nt, n))
        for k in range(nt):
            state = FleetState(result.xy[k], result.theta[k], result.v[k], result.omega[k])
            slots = setup.slots(float(result.t[k]), state)
            if not np.allclose(slots.xy, result.slot_xy[k], rtol=0.0, atol=1e-9):
                break
            heading[k] = slots.heading
        else:
            return heading
    if nt < 2:
        return np.asarray(result.theta, dtype=np.float64).copy()
    vel = np.gradient(result.slot_xy, result.t, axis=0)
    moving = np.hypot(vel[..., 0], vel[..., 1]) > 1e-9
    return np.where(moving, np.arctan2(vel[..., 1], vel[..., 0]), result.theta)
