"""The runtime's nodes on the in-process bus and a manual clock: the same bytes as over
Zenoh, deterministic and fast."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("zenoh")

from formation_control.runtime import names, wire  # noqa: E402
from formation_control.runtime.clock import ManualClock, run_ticks  # noqa: E402
from formation_control.runtime.local import run_local  # noqa: E402
from formation_control.runtime.robot import RobotNode  # noqa: E402
from formation_control.runtime.transport import LocalBus  # noqa: E402
from formation_control.scenario import load_builtin  # noqa: E402
from formation_control.sim import metrics  # noqa: E402
from formation_control.sim.simulator import simulate  # noqa: E402

START = 1_000_000.0


@pytest.fixture(scope="module")
def simulation():
    _, setup, params, seed = load_builtin("simulation", duration=8.0)
    return setup, params, seed


def test_the_networked_nodes_reproduce_the_simulator(simulation):
    setup, params, seed = simulation
    ref = simulate(setup, params, seed)
    run = run_local(setup, params, seed)
    res = run.result
    # the same controller, plant and streams: equal up to the CDR round trip's rounding
    assert np.abs(res.xy - ref.xy).max() < 1e-9
    assert np.abs(res.left - ref.left).max() < 1e-9
    assert np.array_equal(res.slot_xy, ref.slot_xy)
    steps = int(round(setup.duration / params.dt))
    assert run.controller.counts.accepted == setup.n * (steps + 1)  # states of 0..T
    assert sum(r.counts.accepted for r in run.robots) == setup.n * steps
    assert all(r.counts.watchdog_ticks == 0 for r in run.robots)


def _robot(setup, params, seed):
    clock = ManualClock(START)
    bus = LocalBus(clock)
    node = RobotNode(setup, 0, params.dt, seed, bus, clock, START)
    return clock, bus, node


def test_watchdog_stops_the_wheels_within_half_a_second(simulation):
    setup, params, seed = simulation
    clock, bus, node = _robot(setup, params, seed)
    pub = bus.publisher(names.cmd_vel(0), wire.TWIST)
    dt = params.dt
    for k in range(40):  # 2 s driving at 0.12 m/s
        clock.sleep_until(START + k * dt)
        node.tick(k)
        pub.put(wire.encode_twist(0.12, 0.0))
    assert node.state.v[0] == pytest.approx(0.12)
    last_command = clock.now()
    stopped = None
    for k in range(40, 80):  # the controller has gone quiet
        clock.sleep_until(START + k * dt)
        node.tick(k)
        if stopped is None and node.state.v[0] == 0.0 and node.exec_l[0] == 0.0:
            stopped = clock.now() - last_command
    assert stopped is not None and stopped <= 0.5
    assert node.counts.watchdog_ticks > 0


def test_bad_stale_and_out_of_order_commands_are_dropped_and_counted(simulation):
    setup, params, seed = simulation
    clock, bus, node = _robot(setup, params, seed)
    gid = bytes(16)

    def att(seq, age=0.0):
        return wire.Attachment(seq, int((clock.now() - age) * 1e9), gid).encode()

    node.on_command(wire.encode_twist(0.1, 0.0), att(5))
    node.on_command(wire.encode_twist(0.3, 0.0), att(4))  # older sequence number
    node.on_command(wire.encode_twist(0.3, 0.0), att(5))  # repeated
    node.on_command(wire.encode_twist(0.3, 0.0), att(9, age=1.0))  # stale stamp
    node.on_command(wire.encode_twist(float("nan"), 0.0), att(10))
    node.on_command(wire.encode_twist(0.3, 0.0)[:-3], att(11))  # truncated CDR
    node.on_command(wire.encode_twist(0.3, 0.0), att(12)[:20])  # short attachment
    node.on_command(wire.encode_twist(0.3, 0.0), None)
    c = node.counts
    assert (c.received, c.accepted, c.out_of_order, c.stale, c.malformed) == (8, 1, 2, 1, 4)
    assert node.command() == (0.1, 0.0)


def test_the_robot_applies_its_own_limits(simulation):
    setup, params, seed = simulation
    clock, bus, node = _robot(setup, params, seed)
    pub = bus.publisher(names.cmd_vel(0), wire.TWIST)
    pub.put(wire.encode_twist(50.0, -80.0))
    v, w = node.command()
    assert v == setup.robot.speed_max and w == -setup.robot.omega_max
    node.tick(0)
    node.tick(1)
    room = setup.robot.accel_max * params.dt  # one period of wheel acceleration
    assert np.all(np.abs(np.r_[node.exec_l, node.exec_r]) <= room + 1e-12)
    assert np.all(np.isfinite(node.state.xy))


def test_a_silent_robot_leaves_the_fleet_as_an_obstacle_and_rejoins(simulation):
    setup, params, seed = simulation
    silent = range(60, 100)  # 3-5 s
    seen = {}

    def on_tick(k, robots, controller):
        r = robots[2]
        if k == silent[0]:
            r.real_publish, r.publish = r.publish, lambda *a: None
        if k == silent[-1] + 1:
            r.publish = r.real_publish
        seen[k] = controller.active

    run = run_local(setup, params, seed, on_tick=on_tick)
    assert 2 in seen[silent[0]]
    assert 2 not in seen[silent[0] + 10]  # timed out within 0.3 s + a tick
    assert seen[silent[0] + 10] == (0, 1, 3, 4)
    obstacles = run.controller._obstacles
    assert 2 in seen[silent[-1] + 3]  # back with its next state
    # told to stop while lost: the commands it was sent are zero
    cmd = run.recorder.cmd[silent[0] + 10 : silent[-1], 2]
    assert np.all(cmd == 0.0)
    assert obstacles is not None
    assert run.robots[2].counts.watchdog_ticks == 0  # it still received (stop) commands
    summary = metrics.summarize(run.result, setup, "s", "default", seed)
    assert summary["collision_steps"] == {"robot_robot": 0, "robot_obstacle": 0}


def test_message_loss_keeps_the_formation_safe():
    _, setup, params, seed = load_builtin("entity", duration=20.0)
    clean = run_local(setup, params, seed).result
    lossy = run_local(setup, params, seed, loss=0.2)
    s = metrics.summarize(lossy.result, setup, "entity", "default", seed)
    assert s["collision_steps"] == {"robot_robot": 0, "robot_obstacle": 0}
    assert lossy.controller.stats()["states"]["lost"] > 0.15 * 3 * 400
    e_clean = metrics.tracking_error(clean)[100:].mean()
    e_lossy = metrics.tracking_error(lossy.result)[100:].mean()
    assert e_lossy <= 2.0 * e_clean


def test_run_ticks_catches_up_or_skips():
    clock = ManualClock(0.0)
    ran = []

    def slow(k):
        ran.append(k)
        if k == 2:
            clock.t += 0.35  # a tick that took 7 periods

    assert run_ticks(clock, 0.0, 0.05, 12, slow, catch_up=False) == 6
    assert ran == [0, 1, 2, 9, 10, 11]
    ran.clear()
    clock.t = 0.0
    assert run_ticks(clock, 0.0, 0.05, 12, slow, catch_up=True) > 0
    assert ran == list(range(12))
