"""Stock ROS 2 messages of one distro, built from rosbags' typestore of that distro.

Fields a distro lacks are left out and fields it adds get their empty value, so the same
calls build valid messages for Humble, Jazzy and Kilted (e.g. ``sensor_msgs/msg/Range``
has ``variance`` from Jazzy on).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from formation_control.record.distro import DEFAULT_DISTRO, typestore

__all__ = ["Messages"]

_NS = 1_000_000_000


class Messages:
    """Constructors and the CDR serialiser of one distro's message classes."""

    def __init__(self, distro: str = DEFAULT_DISTRO) -> None:
        self.distro = distro
        self.store = typestore(distro)
        self.types: dict[str, Any] = self.store.types

    def serialize(self, msg: Any) -> bytes:
        """The message's CDR bytes (little-endian, with the 4-byte encapsulation header)."""
        return bytes(self.store.serialize_cdr(msg, msg.__msgtype__))

    def has_field(self, msgtype: str, name: str) -> bool:
        return name in self.types[msgtype].__dataclass_fields__

    # ------------------------------------------------------------------ geometry

    def time(self, ns: int) -> Any:
        return self.types["builtin_interfaces/msg/Time"](sec=ns // _NS, nanosec=ns % _NS)

    def header(self, ns: int, frame: str) -> Any:
        return self.types["std_msgs/msg/Header"](stamp=self.time(ns), frame_id=frame)

    def point(self, x: float, y: float, z: float = 0.0) -> Any:
        return self.types["geometry_msgs/msg/Point"](x=x, y=y, z=z)

    def vector(self, x: float, y: float, z: float = 0.0) -> Any:
        return self.types["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)

    def yaw(self, theta: float) -> Any:
        """Unit quaternion of a rotation by ``theta`` (rad) about +z."""
        half = 0.5 * theta
        return self.types["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(half), w=math.cos(half)
        )

    def pose(self, x: float, y: float, theta: float, z: float = 0.0) -> Any:
        return self.types["geometry_msgs/msg/Pose"](
            position=self.point(x, y, z), orientation=self.yaw(theta)
        )

    def twist(self, v: float, omega: float) -> Any:
        return self.types["geometry_msgs/msg/Twist"](
            linear=self.vector(v, 0.0), angular=self.vector(0.0, 0.0, omega)
        )

    def transform(self, ns: int, parent: str, child: str, x: float, y: float, theta: float) -> Any:
        """A planar ``geometry_msgs/msg/TransformStamped`` parent -> child."""
        t = self.types
        return t["geometry_msgs/msg/TransformStamped"](
            header=self.header(ns, parent),
            child_frame_id=child,
            transform=t["geometry_msgs/msg/Transform"](
                translation=self.vector(x, y), rotation=self.yaw(theta)
            ),
        )

    def tf(self, transforms: list[Any]) -> Any:
        return self.types["tf2_msgs/msg/TFMessage"](transforms=transforms)

    # ------------------------------------------------------------------ messages

    def odometry(
        self,
        header: Any,
        child: str,
        pose: Any,
        twist: Any,
        pose_covariance: np.ndarray,
    ) -> Any:
        """A ``nav_msgs/msg/Odometry``; ``pose_covariance`` the 36 row-major entries over
        (x, y, z, roll, pitch, yaw); the twist covariance is zero."""
        t = self.types
        return t["nav_msgs/msg/Odometry"](
            header=header,
            child_frame_id=child,
            pose=t["geometry_msgs/msg/PoseWithCovariance"](
                pose=pose, covariance=np.asarray(pose_covariance, dtype=np.float64)
            ),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](
                twist=twist, covariance=np.zeros(36, dtype=np.float64)
            ),
        )

    def range(
        self,
        header: Any,
        reading: float,
        field_of_view: float,
        min_range: float,
        max_range: float,
        variance: float,
    ) -> Any:
        """An ULTRASOUND ``sensor_msgs/msg/Range``; ``variance`` where the distro has it."""
        cls = self.types["sensor_msgs/msg/Range"]
        fields: dict[str, Any] = {
            "header": header,
            "radiation_type": cls.ULTRASOUND,
            "field_of_view": field_of_view,
            "min_range": min_range,
            "max_range": max_range,
            "range": reading,
        }
        if "variance" in cls.__dataclass_fields__:
            fields["variance"] = variance
        return cls(**fields)

    def marker(
        self,
        header: Any,
        ns: str,
        ident: int,
        kind: str,
        *,
        scale: tuple[float, float, float],
        color: tuple[float, float, float, float],
        pose: Any | None = None,
        points: list[Any] | None = None,
        frame_locked: bool = False,
    ) -> Any:
        """A ``visualization_msgs/msg/Marker`` of type ``kind`` (``"CUBE"``,
        ``"CYLINDER"``, ``"LINE_STRIP"``...), action ADD, infinite lifetime, every unused
        field empty."""
        t = self.types
        cls = t["visualization_msgs/msg/Marker"]
        empty = np.zeros(0, dtype=np.uint8)
        fields: dict[str, Any] = {
            "header": header,
            "ns": ns,
            "id": ident,
            "type": getattr(cls, kind),
            "action": cls.ADD,
            "pose": pose if pose is not None else self.pose(0.0, 0.0, 0.0),
            "scale": self.vector(*scale),
            "color": t["std_msgs/msg/ColorRGBA"](r=color[0], g=color[1], b=color[2], a=color[3]),
            "lifetime": t["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
            "frame_locked": frame_locked,
            "points": points or [],
            "colors": [],
            "texture_resource": "",
            "texture": t["sensor_msgs/msg/CompressedImage"](
                header=self.header(0, ""), format="", data=empty
            ),
            "uv_coordinates": [],
            "text": "",
            "mesh_resource": "",
            "mesh_file": t["visualization_msgs/msg/MeshFile"](filename="", data=empty),
            "mesh_use_embedded_materials": False,
        }
        known = cls.__dataclass_fields__
        return cls(**{k: v for k, v in fields.items() if k in known})

    def marker_array(self, markers: list[Any]) -> Any:
        return self.types["visualization_msgs/msg/MarkerArray"](markers=markers)
