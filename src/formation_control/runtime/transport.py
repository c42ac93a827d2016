"""The message bus the runtime's nodes talk over: Zenoh in rmw_zenoh's format, or an
in-process bus with the same bytes for tests.

A node asks the bus for publishers (``publisher(topic, msgtype)``; each has its GID
and sequence counter, and attaches rmw_zenoh's 33-byte attachment to every sample) and
subscriptions (``subscribe(topic, msgtype, callback)``; the callback gets the payload
and the attachment bytes). :class:`ZenohBus` opens a Zenoh session in peer mode
(client mode to reach a router): it listens and connects only where
:class:`TransportConfig` says (loopback by default), never scouts by multicast, and
with a credentials file authenticates every link by Zenoh's user/password scheme, so
a peer without them cannot exchange a single sample with the fleet.
"""

from __future__ import annotations

import json
import os
import threading
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from formation_control.runtime import wire
from formation_control.runtime.clock import Clock

Callback = Callable[[bytes, bytes | None], None]

DEFAULT_PORT = 7447
DEFAULT_ENDPOINT = f"tcp/127.0.0.1:{DEFAULT_PORT}"
TRANSPORTS = ("zenoh", "ros2")
POLL_DEPTH = 16  # samples a polled subscription holds per topic (20 Hz: 0.8 s of states)


@dataclass(frozen=True)
class TransportConfig:
    """Where a node listens and connects, and how it proves who it is.

    listen / connect: Zenoh endpoints (``tcp/127.0.0.1:7447``); mode ``peer`` (no router
    needed) or ``client`` (through the router in ``connect``); credentials: a file with
    one ``user:password`` line, used both as this node's login and as the list of logins
    it accepts (None: no authentication); domain: the ROS domain id of the keys; kind:
    ``zenoh`` (this module's buses) or ``ros2`` (rclpy, :mod:`.ros2_bus`: DDS's own
    discovery, so no endpoints, mode or credentials).
    """

    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    mode: str = "peer"
    credentials: Path | None = None
    domain: int = 0
    distro: str = wire.DEFAULT_DISTRO
    kind: str = "zenoh"

    def __post_init__(self) -> None:
        if self.kind not in TRANSPORTS:
            raise ValueError(f"transport {self.kind!r}; expected one of: {', '.join(TRANSPORTS)}")
        if self.kind == "ros2":
            zenoh_only = {
                "listen": bool(self.listen),
                "connect": bool(self.connect),
                "mode client": self.mode == "client",
                "credentials": self.credentials is not None,
            }
            used = [name for name, on in zenoh_only.items() if on]
            if used:
                raise ValueError(
                    f"transport ros2: {used[0]} is a Zenoh setting (DDS discovers its peers "
                    "itself and has no authentication here); use the zenoh transport"
                )
        if self.mode not in ("peer", "client"):
            raise ValueError(f"transport mode {self.mode!r}; expected peer or client")
        if not 0 <= self.domain <= 232:
            raise ValueError(f"transport domain {self.domain}; expected 0-232")
        wire.check_distro(self.distro)  # an unknown distro is an error here


def env_domain() -> int:
    """The ROS domain id in ``ROS_DOMAIN_ID`` (0 when unset), as ROS 2 reads it."""
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return 0
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"ROS_DOMAIN_ID={text!r}: expected an integer 0-232") from None


def read_credentials(path: Path) -> tuple[str, str]:
    """(user, password) from the first line ``user:password`` of a credentials file."""
    try:
        line = path.read_text().strip().splitlines()[0]
    except (OSError, IndexError) as exc:
        raise ValueError(f"credentials file {str(path)!r}: cannot read it ({exc})") from None
    user, sep, password = line.partition(":")
    if not sep or not user or not password:
        raise ValueError(f"credentials file {str(path)!r}: expected one line user:password")
    return user, password


class Publisher:
    """One topic's publisher: stamps each sample with its sequence number, the clock's
    time and its GID."""

    def __init__(self, put: Callable[[bytes, bytes], None], clock: Clock) -> None:
        self._put = put
        self._clock = clock
        self.gid = wire.new_gid()
        self.sequence = 0

    def put(self, payload: bytes) -> None:
        self.sequence += 1
        stamp = int(self._clock.now() * 1e9)
        self._put(payload, wire.Attachment(self.sequence, stamp, self.gid).encode())


class Bus(Protocol):
    """A node's bus. ``subscribe(..., polled=True)``: the callback may run at the node's
    next ``poll()``, in the thread that polls, rather than when the sample arrives (the
    controller takes the fleet's states at its tick: it drains them all at once)."""

    distro: str

    def publisher(self, topic: str, msgtype: str, *, block: bool = False) -> Publisher: ...

    def subscribe(
        self, topic: str, msgtype: str, callback: Callback, *, polled: bool = False
    ) -> None: ...

    def poll(self) -> None: ...

    def close(self) -> None: ...


class Lossy:
    """A callback that drops each sample with probability ``p`` (seeded), to test the
    system under message loss; ``dropped`` counts them."""

    def __init__(self, callback: Callback, p: float, rng: np.random.Generator) -> None:
        self.callback, self.p, self.rng, self.dropped = callback, p, rng, 0
        self._lock = threading.Lock()

    def __call__(self, payload: bytes, attachment: bytes | None) -> None:
        with self._lock:
            drop = self.rng.random() < self.p
            self.dropped += int(drop)
        if not drop:
            self.callback(payload, attachment)


@dataclass
class LocalBus:
    """Every node of one process on one bus: delivery is immediate and synchronous,
    through the same keys, attachments and CDR bytes as on Zenoh."""

    clock: Clock
    domain: int = 0
    distro: str = wire.DEFAULT_DISTRO
    _subs: dict[str, list[Callback]] = field(default_factory=lambda: defaultdict(list))

    def _key(self, topic: str, msgtype: str) -> str:
        return wire.topic_key(self.domain, topic, msgtype, self.distro)

    def publisher(self, topic: str, msgtype: str, *, block: bool = False) -> Publisher:
        key = self._key(topic, msgtype)

        def put(payload: bytes, attachment: bytes) -> None:
            for cb in list(self._subs.get(key, ())):
                cb(payload, attachment)

        return Publisher(put, self.clock)

    def subscribe(
        self, topic: str, msgtype: str, callback: Callback, *, polled: bool = False
    ) -> None:
        """Delivery is immediate, ``polled`` or not."""
        self._subs[self._key(topic, msgtype)].append(callback)

    def poll(self) -> None:
        """Nothing waits to be delivered here."""

    def close(self) -> None:
        self._subs.clear()


def zenoh_config(cfg: TransportConfig) -> Any:
    """The Zenoh session configuration of ``cfg``."""
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(cfg.mode))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", json.dumps(list(cfg.listen)))
    conf.insert_json5("connect/endpoints", json.dumps(list(cfg.connect)))
    if cfg.credentials is not None:
        user, password = read_credentials(cfg.credentials)
        auth = {"user": user, "password": password, "dictionary_file": str(cfg.credentials)}
        conf.insert_json5("transport/auth/usrpwd", json.dumps(auth))
    return conf


class ZenohBus:
    """A Zenoh session speaking rmw_zenoh's format, visible as ROS 2 node ``node``."""

    def __init__(self, cfg: TransportConfig, clock: Clock, node: str) -> None:
        import zenoh

        self.cfg, self.clock, self.node = cfg, clock, node
        self.distro = cfg.distro
        try:
            self.session = zenoh.open(zenoh_config(cfg))
        except zenoh.ZError as exc:
            raise ValueError(f"cannot open the Zenoh session: {exc}") from None
        self._zid = str(self.session.zid())
        self._keep: list[Any] = []
        self._polled: list[tuple[Any, Callable[[Any], None]]] = []
        self._ident = 0
        self._token(wire.node_token(cfg.domain, self._zid, node))

    def _token(self, key: str) -> None:
        self._keep.append(self.session.liveliness().declare_token(key))

    def _entity(self, kind: str, topic: str, msgtype: str) -> None:
        self._ident += 1
        c = self.cfg
        self._token(
            wire.entity_token(
                c.domain, self._zid, self._ident, kind, self.node, topic, msgtype, distro=c.distro
            )
        )

    def publisher(self, topic: str, msgtype: str, *, block: bool = False) -> Publisher:
        """A publisher that drops samples when the link is congested (fresh data matters
        more than old), or with ``block`` waits (for samples that must all arrive).

        Samples are batched (not ``express``): the samples a node puts in one burst (a
        robot's state, the controller's commands) leave in one write per link, at a
        fraction of the CPU of a write each, and with a shorter tail of latency when
        many processes share few cores (``docs/benchmarks/runtime.md``)."""
        import zenoh

        key = wire.topic_key(self.cfg.domain, topic, msgtype, self.cfg.distro)
        cc = zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP
        pub = self.session.declare_publisher(key, express=False, congestion_control=cc)
        self._keep.append(pub)
        self._entity("MP", topic, msgtype)

        def put(payload: bytes, attachment: bytes) -> None:
            pub.put(payload, attachment=attachment)

        return Publisher(put, self.clock)

    def subscribe(
        self, topic: str, msgtype: str, callback: Callback, *, polled: bool = False
    ) -> None:
        """Callbacks run on Zenoh's receiving thread (they are short here: decode and
        store, or queue the bytes), not on a Python thread of its own per subscription,
        which would cost a thread per topic and a thread switch per sample. ``polled``:
        samples wait in a ring of :data:`POLL_DEPTH` (the oldest dropped) for
        :meth:`poll`, which runs the callbacks in its own thread."""
        import zenoh

        key = wire.topic_key(self.cfg.domain, topic, msgtype, self.cfg.distro)

        def on_sample(sample: Any) -> None:
            att = sample.attachment
            callback(
                bytes(sample.payload.to_bytes()), None if att is None else bytes(att.to_bytes())
            )

        sub: Any
        if polled:
            sub = self.session.declare_subscriber(key, zenoh.handlers.RingChannel(POLL_DEPTH))
            self._polled.append((sub, on_sample))
        else:
            handler = zenoh.handlers.Callback(on_sample, indirect=False)
            sub = self.session.declare_subscriber(key, handler)
        self._keep.append(sub)
        self._entity("MS", topic, msgtype)

    def poll(self) -> None:
        """Run the callbacks of every sample the polled subscriptions hold, oldest first
        per topic."""
        for sub, on_sample in self._polled:
            while (sample := sub.try_recv()) is not None:
                on_sample(sample)

    def close(self) -> None:
        for entity in reversed(self._keep):
            try:
                entity.undeclare()
            except Exception:  # noqa: BLE001 - a session being torn down
                pass
        self._keep.clear()
        self._polled.clear()
        self.session.close()


def open_bus(cfg: TransportConfig, clock: Clock, node: str) -> Bus:
    """The bus ``cfg`` names, as ROS 2 node ``node``."""
    if cfg.kind == "ros2":
        from formation_control.runtime.ros2_bus import Ros2Bus

        return Ros2Bus(cfg, clock, node)
    return ZenohBus(cfg, clock, node)
