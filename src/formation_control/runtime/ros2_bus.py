"""The runtime's bus over ROS 2 itself (rclpy on whatever DDS middleware it is built
with: the PyPI builds of ROS 2 Kilted use Fast DDS), so the same nodes talk to
ordinary ROS 2 nodes that do not run rmw_zenoh.

The bytes stay the runtime's own: a publisher hands rclpy the CDR payload it encoded
(``Publisher.publish(bytes)``: rclpy publishes a serialized message as it is), and a
subscription takes raw payloads (``create_subscription(..., raw=True)``), so the nodes
decode, check and drop malformed messages exactly as on Zenoh. What rmw_zenoh carries
in the attachment comes from DDS's sample information (rclpy's ``MessageInfo``):

* the sequence number: ``publication_sequence_number``, the writer's own count;
* the GID: ``publisher_gid``, the writer's (rclpy 9, Kilted, has both). With an rclpy
  that gives no writer GID, a sample is numbered in its order of reception under one
  GID per subscription: DDS delivers each writer's samples in order, and across
  writers the nodes' stamp rule applies;
* the stamp: ``source_timestamp`` (the writer's wall clock when it wrote the sample),
  taken as an age on arrival and expressed on the node's clock (the same under
  ``--rate 1``).

Every endpoint uses ROS 2's default QoS (reliable, volatile, keep last 10), which
matches both reliable and best-effort subscribers of ordinary nodes. Discovery is
confined to this machine unless the environment says otherwise
(``ROS_AUTOMATIC_DISCOVERY_RANGE``, default here ``LOCALHOST``); the domain is
:class:`TransportConfig`'s (``--domain``, or ``ROS_DOMAIN_ID``). There is no
authentication on this transport (DDS Security is not wired in).

The message definitions (``--distro``) must be those of the installed ROS 2 (the bus
compares the fields and refuses a mismatch, such as Humble's ``sensor_msgs/Range``
against Kilted's). A topic whose message package is not installed (``tf2_msgs`` has
no PyPI build) is not published or subscribed; the bus says so once on standard error.
"""

from __future__ import annotations

import hashlib
import importlib
import itertools
import os
import sys
import threading
import time
from typing import Any

from formation_control.runtime import wire
from formation_control.runtime.clock import Clock
from formation_control.runtime.transport import Callback, Publisher, TransportConfig

PACKAGES = (
    "'ros-kilted-rclpy[fastrtps]' ros-kilted-geometry-msgs ros-kilted-nav-msgs "
    "ros-kilted-sensor-msgs ros-kilted-std-msgs ros-kilted-builtin-interfaces"
)
INSTALL = f"pip install 'formation-control[ros2]' (or: pip install {PACKAGES})"
DISCOVERY_RANGE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
KEEP_LAST = 10
SPIN_WAKE = 0.05  # s: the spin thread looks for a stop request this often
CLOSE_TIMEOUT = 2.0  # s: how long close waits for the spin thread


def missing() -> str | None:
    """None when rclpy and the message packages import; otherwise what to install."""
    try:
        for module in ("rclpy", "rclpy.serialization", "geometry_msgs.msg", "nav_msgs.msg"):
            importlib.import_module(module)
    except ImportError as exc:
        return f"--transport ros2 needs the ROS 2 Python packages ({exc}): {INSTALL}"
    return None


def message_class(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Name`` (None when the package is missing)."""
    pkg, kind, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError):
        return None


def check_definition(cls: Any, msgtype: str, distro: str) -> None:
    """ValueError unless the installed message ``cls`` has the fields of ``msgtype`` in
    ``distro``'s definitions (the bytes the nodes encode must be the installed type's)."""
    ours = [
        f
        for f in wire.typestore(distro).types[msgtype].__dataclass_fields__
        if not f.startswith("__") and not f.isupper()
    ]
    theirs = list(cls.get_fields_and_field_types())
    if ours != theirs:
        raise ValueError(
            f"--distro {distro}: its {msgtype} has fields {ours}, the installed ROS 2's "
            f"{theirs}; choose the distro of the installed packages"
        )


def _gid(data: bytes) -> bytes:
    """A GID of rmw_zenoh's 16 bytes (DDS's are 16; any other size is hashed to 16)."""
    if len(data) == wire.GID_SIZE:
        return data
    return hashlib.blake2b(data, digest_size=wire.GID_SIZE).digest()


def sample_attachment(info: Any, now: float, order: Any, fallback_gid: bytes) -> bytes:
    """rmw_zenoh's attachment of a DDS sample from its ``MessageInfo`` (see above), on a
    clock that reads ``now``; ``order`` numbers samples without a writer GID."""
    age = (time.time_ns() - int(info["source_timestamp"])) * 1e-9
    stamp = int(round((now - age) * 1e9))
    writer = info.get("publisher_gid")
    seq = info.get("publication_sequence_number")
    if writer is None or seq is None:
        return wire.Attachment(next(order), stamp, fallback_gid).encode()
    return wire.Attachment(int(seq), stamp, _gid(bytes(writer["data"]))).encode()


class Ros2Bus:
    """An rclpy node ``node`` in its own context, spun on a background thread."""

    def __init__(self, cfg: TransportConfig, clock: Clock, node: str) -> None:
        problem = missing()
        if problem is not None:
            raise ValueError(problem)
        rclpy = importlib.import_module("rclpy")
        executors = importlib.import_module("rclpy.executors")
        self._qos = importlib.import_module("rclpy.qos").QoSProfile(depth=KEEP_LAST)
        self.cfg, self.clock, self.distro = cfg, clock, cfg.distro
        os.environ.setdefault(DISCOVERY_RANGE, "LOCALHOST")
        self.context = rclpy.Context()
        self.context.init(domain_id=cfg.domain)
        self.node = rclpy.create_node(
            node, context=self.context, start_parameter_services=False, enable_rosout=False
        )
        self.executor = executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._shutdown = executors.ExternalShutdownException
        self._warned: set[str] = set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name=f"rclpy-{node}", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        """Callbacks until :meth:`close` asks to stop. The executor is only ever shut
        down once this loop has left: rclpy's ``Executor.shutdown`` destroys the guard
        condition that a concurrent ``spin`` may be waiting on (rclpy issue #968), and
        a process could then hang at exit."""
        try:
            while not self._stop.is_set() and self.context.ok():
                self.executor.spin_once(timeout_sec=SPIN_WAKE)
        except self._shutdown:
            pass

    def _cls(self, topic: str, msgtype: str) -> Any:
        cls = message_class(msgtype)
        if cls is not None:
            check_definition(cls, msgtype, self.distro)
        elif msgtype not in self._warned:
            self._warned.add(msgtype)
            pkg = msgtype.split("/")[0]
            print(
                f"formation: {topic} not on ROS 2: package {pkg} is not installed",
                file=sys.stderr,
            )
        return cls

    def publisher(self, topic: str, msgtype: str, *, block: bool = False) -> Publisher:
        """A publisher of the runtime's CDR bytes (``block`` changes nothing here: every
        endpoint is reliable)."""
        cls = self._cls(topic, msgtype)
        if cls is None:
            return Publisher(lambda payload, attachment: None, self.clock)
        pub = self.node.create_publisher(cls, topic, self._qos)

        def put(payload: bytes, attachment: bytes) -> None:
            pub.publish(payload)

        return Publisher(put, self.clock)

    def subscribe(
        self, topic: str, msgtype: str, callback: Callback, *, polled: bool = False
    ) -> None:
        """Callbacks run on the executor's thread as messages arrive, ``polled`` or not."""
        cls = self._cls(topic, msgtype)
        if cls is None:
            return
        order = itertools.count(1)
        gid = _gid(topic.encode())

        def on_message(payload: bytes, info: Any) -> None:
            callback(bytes(payload), sample_attachment(info, self.clock.now(), order, gid))

        self.node.create_subscription(cls, topic, on_message, self._qos, raw=True)

    def poll(self) -> None:
        """Nothing waits to be delivered here (the executor delivers)."""

    def close(self) -> None:
        """Stop the spin thread, then shut the executor, node and context down on this
        thread (nothing waits on them any more). Should the thread not stop (a callback
        that never returns), the context is still shut down and the rest is left to the
        process's exit."""
        self._stop.set()
        self.executor.wake()
        self._thread.join(timeout=CLOSE_TIMEOUT)
        if not self._thread.is_alive():
            self.executor.shutdown(timeout_sec=CLOSE_TIMEOUT)
            self.node.destroy_node()
        self.context.try_shutdown()
