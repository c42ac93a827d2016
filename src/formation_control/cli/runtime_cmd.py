"""``formation control FILE``, ``formation robot FILE --id N`` and ``formation launch FILE
--out DIR``: the scenario's fleet as processes over Zenoh (see
:mod:`formation_control.runtime`).

Transport options (control and robot): ``--listen`` / ``--connect`` Zenoh endpoints
(repeatable; default: the controller listens on tcp/127.0.0.1:7447, a robot connects
there), ``--mode peer|client`` (client: through a router in ``--connect``),
``--credentials FILE`` (one ``user:password`` line: Zenoh user/password authentication),
``--domain``, ``--distro``; or the same keys under ``transport:`` in ``--config FILE``
(YAML; options on the command line win). ``--transport ros2`` (control, robot and
launch; config key ``kind``) talks over rclpy instead (:mod:`~formation_control.runtime.ros2_bus`):
no endpoints, mode or credentials; the domain defaults to ``ROS_DOMAIN_ID``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import yaml

from formation_control.cli.errors import CLIError
from formation_control.cli.reproduce import check_writable, nonnegative_int, summary_paragraph
from formation_control.cli.run import add_record_arguments, record_options

_CONFIG_KEYS = {"listen", "connect", "mode", "credentials", "domain", "distro", "kind"}


def _fraction(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1), got {text!r}") from None
    if not 0.0 <= x < 1.0:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1), got {text!r}")
    return x


def _positive(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not x > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return x


def _common(p: Any, *, node: bool) -> None:
    p.add_argument("file", type=Path, metavar="FILE", help="scenario file (YAML)")
    p.add_argument(
        "--seed", type=nonnegative_int, default=None, metavar="N", help="seed (default: file's)"
    )
    p.add_argument(
        "--rate",
        type=_positive,
        default=1.0,
        metavar="X",
        help="run X times faster than real time (default 1)",
    )
    p.add_argument(
        "--drop",
        type=_fraction,
        default=0.0,
        metavar="P",
        help="drop this fraction of received states/commands (loss testing)",
    )
    p.add_argument(
        "--transport",
        choices=("zenoh", "ros2"),
        default=None,
        help="zenoh (default; rmw_zenoh's format) or ros2 (rclpy, for DDS users)",
    )
    if not node:
        return
    p.add_argument(
        "--credentials",
        type=Path,
        default=None,
        metavar="FILE",
        help="user:password file for Zenoh authentication",
    )
    p.add_argument("--listen", action="append", default=None, metavar="ENDPOINT")
    p.add_argument("--connect", action="append", default=None, metavar="ENDPOINT")
    p.add_argument("--mode", choices=("peer", "client"), default=None)
    p.add_argument("--domain", type=int, default=None, metavar="ID", help="ROS domain id")
    p.add_argument("--distro", default=None, help="ROS 2 message definitions (default kilted)")
    p.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="FILE",
        help="YAML file with a transport: section",
    )
    p.add_argument(
        "--start-at",
        type=float,
        default=None,
        metavar="EPOCH",
        help="start time, Unix seconds (default: the next whole second)",
    )
    p.add_argument("--wait-start", action="store_true", help=argparse.SUPPRESS)
    p.add_argument(
        "--stats",
        type=Path,
        default=None,
        metavar="FILE",
        help="write the node's statistics (JSON) here on exit",
    )


def add_parser(sub: Any) -> None:
    """Register the ``control``, ``robot`` and ``launch`` verbs."""
    c = sub.add_parser(
        "control",
        help="run the fleet controller as a networked process",
        description="The upper computer: the scenario's fleet controller at "
        "20 Hz, fed by the robots' states over Zenoh.",
    )
    _common(c, node=True)
    c.add_argument(
        "--state-timeout",
        type=_positive,
        default=0.3,
        metavar="S",
        help="a robot silent this long leaves the fleet (default 0.3 s)",
    )
    c.add_argument(
        "--diagnostics",
        type=Path,
        default=None,
        metavar="FILE",
        help="write the controller's forces and flags (npz) here on exit",
    )
    c.set_defaults(func=run_control)
    r = sub.add_parser(
        "robot",
        help="run one robot as a networked process",
        description="One lower computer: robot N's plant, encoders and sonar "
        "ring, driven by the commands it receives over Zenoh.",
    )
    _common(r, node=True)
    who = r.add_mutually_exclusive_group(required=True)
    who.add_argument("--id", type=nonnegative_int, metavar="N", help="robot index")
    who.add_argument("--standby", action="store_true", help=argparse.SUPPRESS)
    r.add_argument(
        "--cmd-timeout",
        type=_positive,
        default=0.25,
        metavar="S",
        help="stop the wheels after S s without a command (default 0.25)",
    )
    r.add_argument(
        "--initial", default=None, metavar="X,Y,THETA", help="start pose instead of the scenario's"
    )
    r.set_defaults(func=run_robot)
    la = sub.add_parser(
        "launch",
        help="run the controller and every robot as processes",
        description="Start the controller and one process per robot on "
        "loopback, run the scenario, stop them, and write the outputs of "
        "formation run from what crossed the network.",
    )
    _common(la, node=False)
    la.add_argument("--out", required=True, type=Path, metavar="DIR", help="output directory")
    add_record_arguments(la)
    la.add_argument("--quiet", action="store_true", help="no progress output on stderr")
    la.set_defaults(func=run_launch)


def _load(args: argparse.Namespace) -> tuple[Any, Any, Any, int]:
    from formation_control.scenario import ScenarioError, load

    try:
        scenario, setup, params, seed = load(args.file)
    except ScenarioError as exc:
        raise CLIError(exc.summary()) from None
    return scenario, setup, params, seed if args.seed is None else args.seed


def _config(
    args: argparse.Namespace, default_listen: tuple[str, ...], default_connect: tuple[str, ...]
) -> Any:
    from formation_control.runtime.transport import TransportConfig, env_domain

    conf: dict[str, Any] = {}
    if args.config is not None:
        try:
            data = yaml.safe_load(args.config.read_text()) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise CLIError(f"--config {str(args.config)!r}: cannot read it ({exc})") from None
        section = data.get("transport", {}) if isinstance(data, dict) else None
        if not isinstance(section, dict):
            raise CLIError(f"--config {str(args.config)!r}: expected a transport: mapping")
        unknown = set(section) - _CONFIG_KEYS
        if unknown:
            raise CLIError(
                f"--config {str(args.config)!r}: unknown transport key "
                f"{sorted(unknown)[0]!r}; expected {sorted(_CONFIG_KEYS)}"
            )
        conf.update(section)
    for key in _CONFIG_KEYS:
        value = getattr(args, "transport" if key == "kind" else key, None)
        if value is not None:
            conf[key] = value
    kind = str(conf.get("kind", "zenoh"))
    if kind == "ros2":  # DDS finds its peers itself
        default_listen = default_connect = ()
    listen = conf.get("listen", default_listen)
    connect = conf.get("connect", default_connect)
    creds = conf.get("credentials")
    try:
        domain = conf["domain"] if "domain" in conf else env_domain() if kind == "ros2" else 0
        cfg = TransportConfig(
            listen=tuple(str(e) for e in listen),
            connect=tuple(str(e) for e in connect),
            mode=str(conf.get("mode", "peer")),
            credentials=Path(creds) if creds else None,
            domain=int(domain),
            distro=str(conf.get("distro", "kilted")),
            kind=kind,
        )
    except (ValueError, TypeError) as exc:
        raise CLIError(f"transport: {exc}") from None
    if kind == "ros2":
        _need_ros2()
    return cfg


def _need_ros2() -> None:
    from formation_control.runtime.ros2_bus import missing

    problem = missing()
    if problem:
        raise CLIError(problem)


def _timing(args: argparse.Namespace) -> Any:
    from formation_control.runtime.process import Timing

    return Timing(start=args.start_at, wait_start=args.wait_start, rate=args.rate)


def _serve(func: Any, *a: Any, **kw: Any) -> int:
    try:
        return int(func(*a, **kw))
    except ValueError as exc:  # bad transport settings, unreadable credentials
        raise CLIError(str(exc)) from None


def run_control(args: argparse.Namespace) -> int:
    from formation_control.runtime.process import serve_controller
    from formation_control.runtime.transport import DEFAULT_ENDPOINT

    _, setup, params, seed = _load(args)
    cfg = _config(args, (DEFAULT_ENDPOINT,), ())
    return _serve(
        serve_controller,
        setup,
        params,
        seed,
        cfg,
        _timing(args),
        state_timeout=args.state_timeout,
        loss=args.drop,
        stats=args.stats,
        diagnostics=args.diagnostics,
    )


def _pose(text: str) -> Any:
    from formation_control.runtime.process import parse_pose

    try:
        return parse_pose(text)
    except ValueError as exc:
        raise CLIError(f"--initial: {exc}") from None


def run_robot(args: argparse.Namespace) -> int:
    from formation_control.runtime.process import serve_robot
    from formation_control.runtime.robot import RobotSafety
    from formation_control.runtime.transport import DEFAULT_ENDPOINT

    _, setup, params, seed = _load(args)
    if args.standby and (args.initial or not args.wait_start):
        raise CLIError("--standby: takes its robot and pose on stdin, after --wait-start")
    if args.id is not None and args.id >= setup.n:
        raise CLIError(f"--id {args.id}: the scenario has robots 0-{setup.n - 1}")
    cfg = _config(args, (), (DEFAULT_ENDPOINT,))
    initial = _pose(args.initial) if args.initial else None
    return _serve(
        serve_robot,
        setup,
        params,
        seed,
        args.id,
        cfg,
        _timing(args),
        safety=RobotSafety(cmd_timeout=args.cmd_timeout),
        initial=initial,
        loss=args.drop,
        stats=args.stats,
    )


def run_launch(args: argparse.Namespace) -> int:
    from formation_control.cli.run import run_extra
    from formation_control.outputs.write_run import Outputs, write_run
    from formation_control.runtime.launch import Faults, launch

    record = record_options(args)
    scenario, setup, params, seed = _load(args)
    out: Path = args.out
    if args.transport == "ros2":
        _need_ros2()
    check_writable(out)
    if not args.quiet:
        print(
            f"launching {setup.name}: 1 controller and {setup.n} robot processes, "
            f"{setup.duration:g} s at {args.rate:g}x over {args.transport or 'zenoh'}",
            file=sys.stderr,
        )
    try:
        done = launch(
            args.file.resolve(),
            setup,
            params.dt,
            seed,
            out / "runtime",
            faults=Faults(loss=args.drop),
            rate=args.rate,
            transport=args.transport or "zenoh",
        )
    except (RuntimeError, ValueError) as exc:
        raise CLIError(f"launch: {exc}") from None
    try:
        run = write_run(
            setup,
            params,
            seed,
            done.result,
            out,
            controller=scenario.controller.type,
            outputs=Outputs(**scenario.outputs.model_dump()),
        )
    except OSError as exc:
        raise CLIError(f"cannot write outputs to {str(out)!r}: {exc}") from None
    from formation_control.runtime.report import runtime_summary

    (out / "runtime.json").write_text(runtime_summary(done))
    print(summary_paragraph(run.summary, out))
    if args.record:
        problem = run_extra("record", setup, done.result, out, **record)
        if problem:
            print(f"formation: error: {problem}", file=sys.stderr)
            return 2
    return 0
