"""Write a simulation run as a rosbag2 (MCAP storage) of stock ROS 2 messages.

The bag is written with the `rosbags <https://gitlab.com/ternaris/rosbags>`_ library
(``rosbags.rosbag2.Writer`` with the MCAP storage plugin; messages are CDR-serialised by
the ROS 2 Humble typestore). Foxglove Studio opens the MCAP file directly; the
directory is a standard rosbag2 bag for ``ros2 bag info / play`` (metadata version 8,
MCAP chunks compressed with zstd, no QoS profiles recorded, so playback uses the defaults).

Layout: ``out_dir/metadata.yaml`` and ``out_dir/<out_dir name>.mcap``.

Timestamps
----------
Simulation time, starting at 0: sample k is stamped ``result.t[k]`` s after the Unix
epoch (1970-01-01T00:00:00Z), both as the bag's log time and in every ``header.stamp``
(``ns = round(t * 1e9)``). This matches ROS's ``use_sim_time`` convention (``/clock``
starting at 0) and keeps the output byte-for-byte reproducible; Foxglove shows it as
elapsed time from 1970.

Topics (N robots named ``robot_1`` ... ``robot_N``, 1-based; SI units: m, rad, m/s, rad/s)
--------------------------------------------------------------------------------------------
``/robot_i/odom`` -- ``nav_msgs/msg/Odometry``, every sample.
    True pose and executed velocity: ``pose.pose.position`` = (x, y, 0) from
    ``result.xy``, ``pose.pose.orientation`` = yaw quaternion of ``result.theta``;
    ``twist.twist.linear.x`` = ``result.v``, ``twist.twist.angular.z`` = ``result.omega``;
    covariances all zero (ground truth). ``header.frame_id`` = ``frame_id``,
    ``child_frame_id`` = ``robot_i/base_link``.
``/robot_i/cmd_vel`` -- ``geometry_msgs/msg/Twist``, every sample.
    The commanded body velocity from the wheel commands: ``linear.x`` =
    (left + right) / 2 (m/s), ``angular.z`` = (right - left) / ``wheel_base`` (rad/s).
``/robot_i/slot`` -- ``geometry_msgs/msg/PoseStamped``, every sample.
    The robot's formation slot (virtual robot): position ``result.slot_xy``, z = 0;
    orientation = the formation (leader) heading at that slot, recomputed exactly with
    ``setup.slots``; when that does not reproduce ``result.slot_xy`` (e.g. a hand-made
    result) it falls back to the direction of the slot velocity (finite differences of
    ``slot_xy``), or the robot's own heading where the slot is at rest.
``/robot_i/sonar_k`` -- ``sensor_msgs/msg/Range``, every sample, k = 1..S (1-based, in
    the order of ``result.sonar_angles``), only when ``result.sonar_ranges`` is set.
    ``radiation_type`` = ULTRASOUND, ``field_of_view`` = ``cone_deg`` in rad,
    ``min_range`` = 0.02 m, ``max_range`` = the ring's ``max_range``, ``range`` = the
    reading (m; these are float32 fields, so ~1e-7 relative rounding);
    ``header.frame_id`` = ``robot_i/sonar_k``. No TF is written: the beam
    angles relative to the heading are in the bag's ``custom_data``
    (``formation_control.sonar_angles_rad``).
``/obstacles`` -- ``visualization_msgs/msg/MarkerArray``, at t = 0 and then at 1 Hz.
    One marker per obstacle (``ns`` "obstacles", ``id`` = index in ``setup.obstacles``):
    circle -> CYLINDER (scale x = y = diameter, z = 0.2 m, standing on z = 0);
    rectangle -> CUBE (oriented, its length x width, 0.2 m high);
    polygon -> closed LINE_STRIP of its corners (scale.x = 0.02 m line width);
    wall -> LINE_STRIP between its end points with scale.x = its thickness.
    Rounding radii of rectangles are added to the box size; those of polygons are not
    drawn.
``/formation`` -- ``visualization_msgs/msg/MarkerArray``, at t = 0 and then at 1 Hz.
    Per formation group g (``ns`` "formation", ``id`` = g): a LINE_STRIP through the
    group's current slots in the order of ``formation.outline_order`` of its offsets,
    closed when it has 3 or more slots (scale.x = 0.02 m).

"1 Hz" means the samples k = 0, s, 2s, ... with s = round(1 s / dt) (s = 20 at
dt = 0.05 s), so each marker topic carries ceil((T + 1) / s) messages.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any, Literal, cast

import numpy as np
from numpy.typing import NDArray

try:
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    from rosbags.typesys.stores import ros2_humble as ros
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "formation_control.record needs the 'rosbags' package: "
        "pip install 'formation-control[record]'"
    ) from exc

from formation_control import atomic
from formation_control.formation import outline_order
from formation_control.geometry import Shapes
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult
from formation_control.state import FleetState

__all__ = ["MARKER_PERIOD", "SONAR_MIN_RANGE", "write_rosbag"]

Array = NDArray[np.float64]

MARKER_PERIOD = 1.0
"""Period of the ``/obstacles`` and ``/formation`` marker arrays, s."""
SONAR_MIN_RANGE = 0.02
"""``min_range`` of the ``sensor_msgs/msg/Range`` messages, m."""
OBSTACLE_HEIGHT = 0.2
"""Height of the obstacle CYLINDER / CUBE markers, m."""
LINE_WIDTH = 0.02
"""Width of the LINE_STRIP markers (polygons, formation outline), m."""

_BAG_VERSION: Literal[8] = 8  # rosbag2 metadata version; 8 is still read by older ros2 bag tooling
_NS = 1_000_000_000
_OBSTACLE_COLOR = (0.85, 0.25, 0.2, 0.8)
_FORMATION_COLORS = (
    (0.12, 0.47, 0.71, 1.0),
    (1.0, 0.5, 0.05, 1.0),
    (0.17, 0.63, 0.17, 1.0),
    (0.58, 0.4, 0.74, 1.0),
)

# Stock message classes (ROS 2 Humble definitions).
Time = ros.builtin_interfaces__msg__Time
Duration = ros.builtin_interfaces__msg__Duration
Header = ros.std_msgs__msg__Header
ColorRGBA = ros.std_msgs__msg__ColorRGBA
Point = ros.geometry_msgs__msg__Point
Vector3 = ros.geometry_msgs__msg__Vector3
Quaternion = ros.geometry_msgs__msg__Quaternion
Pose = ros.geometry_msgs__msg__Pose
PoseStamped = ros.geometry_msgs__msg__PoseStamped
PoseWithCovariance = ros.geometry_msgs__msg__PoseWithCovariance
Twist = ros.geometry_msgs__msg__Twist
TwistWithCovariance = ros.geometry_msgs__msg__TwistWithCovariance
Odometry = ros.nav_msgs__msg__Odometry
Range = ros.sensor_msgs__msg__Range
CompressedImage = ros.sensor_msgs__msg__CompressedImage
Marker = ros.visualization_msgs__msg__Marker
MarkerArray = ros.visualization_msgs__msg__MarkerArray
MeshFile = ros.visualization_msgs__msg__MeshFile


def write_rosbag(
    out_dir: str | Path, setup: Setup, result: SimResult, *, frame_id: str = "map"
) -> Path:
    """Write ``result`` (a run of ``setup``) as a rosbag2 directory with one MCAP file.

    Parameters
    ----------
    out_dir : the bag directory to create (parents are created); an existing *empty*
        directory is reused.
    setup : the set-up that produced ``result`` (robot wheel base, offsets and groups,
        obstacles, sonar ring).
    result : the recorded run; its N must equal ``setup.n``.
    frame_id : the fixed world frame of every pose, slot and marker.

    Returns
    -------
    The bag directory ``out_dir`` as a ``Path``; the MCAP file is
    ``out_dir / (out_dir.name + ".mcap")``. Topics, message types, units and the
    timestamp convention (simulation time from 0 s) are listed in the module docstring.

    Raises
    ------
    ValueError
        ``out_dir`` exists and is a file or a non-empty directory (nothing is
        overwritten); ``result`` does not match ``setup`` (robot count, array shapes);
        ``result.t`` is not finite, >= 0 and strictly increasing; or ``result`` has
        sonar readings but ``setup.sensors.sonar`` is None or has another count.
    """
    out = Path(out_dir)
    n, nt = _check(setup, result)
    _prepare_dir(out)

    typestore = get_typestore(Stores.ROS2_HUMBLE)
    ser = typestore.serialize_cdr
    t_ns = [int(x) for x in np.rint(np.asarray(result.t, dtype=np.float64) * _NS)]
    stamps = [Time(sec=x // _NS, nanosec=x % _NS) for x in t_ns]
    step = _marker_step(result.t)

    xy = result.xy.tolist()
    theta = result.theta.tolist()
    v = result.v.tolist()
    omega = result.omega.tolist()
    slot = result.slot_xy.tolist()
    cmd_v = ((result.left + result.right) / 2.0).tolist()
    cmd_w = ((result.right - result.left) / setup.robot.wheel_base).tolist()
    slot_heading = _slot_heading(setup, result).tolist()

    sonar = setup.sensors.sonar
    ranges = result.sonar_ranges
    n_sonar = 0 if ranges is None else int(ranges.shape[2])
    range_list = [] if ranges is None else ranges.tolist()
    fov = 0.0 if sonar is None else math.radians(sonar.cone_deg)
    max_range = 0.0 if sonar is None else float(sonar.max_range)

    zeros36 = np.zeros(36, dtype=np.float64)
    names = [f"robot_{i + 1}" for i in range(n)]
    outlines = _outlines(setup)

    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic.replacing_dir(out) as building:  # renamed onto out once complete
        writer = Writer(building, version=_BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        writer.set_custom_data("formation_control.setup", setup.name)
        writer.set_custom_data("formation_control.time_base", "simulation time from 0 s")
        if result.sonar_angles is not None and n_sonar:
            angles = ",".join(repr(float(a)) for a in result.sonar_angles)
            writer.set_custom_data("formation_control.sonar_angles_rad", angles)
        try:
            with writer:
                mtype = "visualization_msgs/msg/MarkerArray"
                c_obst = writer.add_connection("/obstacles", mtype, typestore=typestore)
                c_form = writer.add_connection("/formation", mtype, typestore=typestore)
                conns = []
                for name in names:
                    conns.append(
                        (
                            writer.add_connection(
                                f"/{name}/odom", "nav_msgs/msg/Odometry", typestore=typestore
                            ),
                            writer.add_connection(
                                f"/{name}/cmd_vel", "geometry_msgs/msg/Twist", typestore=typestore
                            ),
                            writer.add_connection(
                                f"/{name}/slot",
                                "geometry_msgs/msg/PoseStamped",
                                typestore=typestore,
                            ),
                            [
                                writer.add_connection(
                                    f"/{name}/sonar_{s + 1}",
                                    "sensor_msgs/msg/Range",
                                    typestore=typestore,
                                )
                                for s in range(n_sonar)
                            ],
                        )
                    )

                for k in range(nt):
                    ts, stamp = t_ns[k], stamps[k]
                    if k % step == 0:
                        header = Header(stamp=stamp, frame_id=frame_id)
                        obst = MarkerArray(
                            markers=_as_markers(_obstacle_markers(setup.obstacles, header))
                        )
                        writer.write(c_obst, ts, ser(obst, MarkerArray.__msgtype__))
                        form = MarkerArray(
                            markers=_as_markers(_formation_markers(outlines, slot[k], header))
                        )
                        writer.write(c_form, ts, ser(form, MarkerArray.__msgtype__))
                    world = Header(stamp=stamp, frame_id=frame_id)
                    for i, (c_odom, c_cmd, c_slot, c_sonar) in enumerate(conns):
                        x, y = xy[k][i]
                        odom = Odometry(
                            header=world,
                            child_frame_id=f"{names[i]}/base_link",
                            pose=PoseWithCovariance(
                                pose=Pose(
                                    position=Point(x=x, y=y, z=0.0), orientation=_yaw(theta[k][i])
                                ),
                                covariance=zeros36,
                            ),
                            twist=TwistWithCovariance(
                                twist=_twist(v[k][i], omega[k][i]), covariance=zeros36
                            ),
                        )
                        writer.write(c_odom, ts, ser(odom, Odometry.__msgtype__))
                        cmd = _twist(cmd_v[k][i], cmd_w[k][i])
                        writer.write(c_cmd, ts, ser(cmd, Twist.__msgtype__))
                        sx, sy = slot[k][i]
                        target = PoseStamped(
                            header=world,
                            pose=Pose(
                                position=Point(x=sx, y=sy, z=0.0),
                                orientation=_yaw(slot_heading[k][i]),
                            ),
                        )
                        writer.write(c_slot, ts, ser(target, PoseStamped.__msgtype__))
                        for s, c_range in enumerate(c_sonar):
                            reading = Range(
                                header=Header(stamp=stamp, frame_id=f"{names[i]}/sonar_{s + 1}"),
                                radiation_type=Range.ULTRASOUND,
                                field_of_view=fov,
                                min_range=SONAR_MIN_RANGE,
                                max_range=max_range,
                                range=range_list[k][i][s],
                            )
                            writer.write(c_range, ts, ser(reading, Range.__msgtype__))
        except BaseException:
            shutil.rmtree(building, ignore_errors=True)  # no half-written bag is left
            raise
    return out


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
    }
    for name, shape in expected.items():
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


def _yaw(theta: float) -> ros.geometry_msgs__msg__Quaternion:
    """Unit quaternion of a rotation by ``theta`` (rad) about +z."""
    half = 0.5 * theta
    return Quaternion(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))


def _twist(v: float, omega: float) -> ros.geometry_msgs__msg__Twist:
    return Twist(linear=Vector3(x=v, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=omega))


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


# ----------------------------------------------------------------------------- markers


def _as_markers(markers: list[ros.visualization_msgs__msg__Marker]) -> list[Any]:
    """The Humble store reuses the Dashing ``MarkerArray`` class, whose annotation names
    the Dashing ``Marker``; the serialiser goes by the Humble definitions, so the Humble
    markers are right at run time and only the static type needs the cast."""
    return cast("list[Any]", markers)


def _marker(
    header: ros.std_msgs__msg__Header,
    ns: str,
    ident: int,
    kind: int,
    *,
    scale: tuple[float, float, float],
    color: tuple[float, float, float, float],
    pose: ros.geometry_msgs__msg__Pose | None = None,
    points: list[ros.geometry_msgs__msg__Point] | None = None,
) -> ros.visualization_msgs__msg__Marker:
    """A Marker with ADD action, infinite lifetime and every unused field empty."""
    empty = np.zeros(0, dtype=np.uint8)
    return Marker(
        header=header,
        ns=ns,
        id=ident,
        type=kind,
        action=Marker.ADD,
        pose=pose if pose is not None else _pose(0.0, 0.0, 0.0, 0.0),
        scale=Vector3(x=scale[0], y=scale[1], z=scale[2]),
        color=ColorRGBA(r=color[0], g=color[1], b=color[2], a=color[3]),
        lifetime=Duration(sec=0, nanosec=0),
        frame_locked=False,
        points=points or [],
        colors=[],
        texture_resource="",
        texture=CompressedImage(
            header=Header(stamp=Time(sec=0, nanosec=0), frame_id=""), format="", data=empty
        ),
        uv_coordinates=[],
        text="",
        mesh_resource="",
        mesh_file=MeshFile(filename="", data=empty),
        mesh_use_embedded_materials=False,
    )


def _pose(x: float, y: float, z: float, yaw: float) -> ros.geometry_msgs__msg__Pose:
    return Pose(position=Point(x=x, y=y, z=z), orientation=_yaw(yaw))


def _distinct(verts: Array) -> Array:
    """Vertices without consecutive repeats (the padding of a Shapes row)."""
    keep = np.ones(len(verts), dtype=bool)
    keep[1:] = np.any(verts[1:] != verts[:-1], axis=1)
    out = verts[keep]
    if len(out) > 1 and np.array_equal(out[0], out[-1]):
        out = out[:-1]
    return out


def _points(xy: Array | list[list[float]], closed: bool) -> list[ros.geometry_msgs__msg__Point]:
    pts = [Point(x=float(p[0]), y=float(p[1]), z=0.0) for p in xy]
    if closed and len(pts) >= 3:
        pts.append(pts[0])
    return pts


def _obstacle_markers(
    obstacles: Shapes, header: ros.std_msgs__msg__Header
) -> list[ros.visualization_msgs__msg__Marker]:
    """One marker per obstacle (types in the module docstring)."""
    out = []
    h = OBSTACLE_HEIGHT
    for j, kind in enumerate(obstacles.kind):
        verts = _distinct(obstacles.vertices[j])
        r = float(obstacles.radius[j])
        if kind == "circle":
            c = verts[0]
            pose = _pose(float(c[0]), float(c[1]), h / 2, 0.0)
            out.append(
                _marker(
                    header,
                    "obstacles",
                    j,
                    Marker.CYLINDER,
                    scale=(2 * r, 2 * r, h),
                    color=_OBSTACLE_COLOR,
                    pose=pose,
                )
            )
        elif kind == "rectangle":
            v = obstacles.vertices[j][:4]  # rear-right, front-right, front-left, rear-left
            c = v.mean(axis=0)
            along, across = v[1] - v[0], v[2] - v[1]
            length, width = float(np.hypot(*along)), float(np.hypot(*across))
            if length > 0:
                yaw = math.atan2(along[1], along[0])
            elif width > 0:
                yaw = math.atan2(across[1], across[0]) - math.pi / 2
            else:
                yaw = 0.0
            pose = _pose(float(c[0]), float(c[1]), h / 2, yaw)
            out.append(
                _marker(
                    header,
                    "obstacles",
                    j,
                    Marker.CUBE,
                    scale=(length + 2 * r, width + 2 * r, h),
                    color=_OBSTACLE_COLOR,
                    pose=pose,
                )
            )
        elif kind == "wall":
            out.append(
                _marker(
                    header,
                    "obstacles",
                    j,
                    Marker.LINE_STRIP,
                    scale=(max(2 * r, LINE_WIDTH), 0.0, 0.0),
                    color=_OBSTACLE_COLOR,
                    points=_points(obstacles.vertices[j][:2], closed=False),
                )
            )
        else:  # polygon
            out.append(
                _marker(
                    header,
                    "obstacles",
                    j,
                    Marker.LINE_STRIP,
                    scale=(LINE_WIDTH, 0.0, 0.0),
                    color=_OBSTACLE_COLOR,
                    points=_points(verts, closed=True),
                )
            )
    return out


def _outlines(setup: Setup) -> list[list[int]]:
    """Per formation group, the robot indices along its outline (closing index included)."""
    out: list[list[int]] = []
    for g in range(int(setup.group.max()) + 1 if setup.n else 0):
        members = np.flatnonzero(setup.group == g)
        if members.size == 0:
            out.append([])
            continue
        order = members[outline_order(setup.offsets[members])].tolist()
        if len(order) >= 3:
            order.append(order[0])
        out.append([int(i) for i in order])
    return out


def _formation_markers(
    outlines: list[list[int]], slot_k: list[list[float]], header: ros.std_msgs__msg__Header
) -> list[ros.visualization_msgs__msg__Marker]:
    """The formation outline of each group through the slots of one sample."""
    return [
        _marker(
            header,
            "formation",
            g,
            Marker.LINE_STRIP,
            scale=(LINE_WIDTH, 0.0, 0.0),
            color=_FORMATION_COLORS[g % len(_FORMATION_COLORS)],
            points=_points([slot_k[i] for i in idx], closed=False),
        )
        for g, idx in enumerate(outlines)
        if idx
    ]
