"""guide_controller and the simulator's active mode over real DDS (loopback, private domain).

The lockstep contract (one guide/force per guide/sensors, same sequence and stamp, a new run at
sequence 0), a closed-loop ride through the graph against the in-process evaluation of the same rail,
seed and cars, a controller killed mid-trip, and bad start parameters.
"""

from __future__ import annotations

import dataclasses
import signal
import time
from types import SimpleNamespace

import numpy as np
import pytest

from helpers import RefusingPublisher, ros_args, run_to_exit

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip('rclpy')
from hsehv_msgs.msg import CarState, GuideForce, GuideSensors, RideQuality  # noqa: E402

from hsehv_control.evaluate import evaluate, make_rail, ride_figures  # noqa: E402
from hsehv_ros.lockstep import LOCKSTEP_QOS  # noqa: E402
from hsehv_ros.qos import STREAM_QOS  # noqa: E402
from hsehv_sim.car import KLK2  # noqa: E402

PLANT = dataclasses.replace(KLK2, m=KLK2.m * 1.08, k=KLK2.k * 0.9, c=KLK2.c * 1.2)
"""The simulated car: not the nominal KLK2 the controller is designed for (within identification error)."""
SPEED = 7.0
TRAVEL = 42.0
SEED = 3


def plant_params(*extra: str) -> list[str]:
    return ros_args(
        f'm:={PLANT.m!r}', f'k:={PLANT.k!r}', f'c:={PLANT.c!r}', 'active:=true', 'answer_timeout:=5.0', *extra
    )


def rail_params(*extra: str) -> list[str]:
    return ros_args(
        'profile.type:=random',
        f'profile.seed:={SEED}',
        'motion.type:=constant',
        f'motion.speed:={SPEED}',
        f'motion.duration:={TRAVEL / SPEED!r}',
        'time_scale:=100.0',
        'samples_per_message:=10',
        'wait_for:=[shoe_excitation=1, car/state=1, guide/sensors=1]',
        'wait_timeout:=120.0',
        *extra,
    )


class States:
    """Collects CarState blocks (and, optionally, guide/force answers)."""

    def __init__(self, node, *, forces: bool = False):
        self.blocks: list[CarState] = []
        self.forces: list[GuideForce] = []
        self.sub = node.create_subscription(CarState, 'car/state', self.blocks.append, STREAM_QOS)
        if forces:
            node.create_subscription(GuideForce, 'guide/force', self.forces.append, stream_qos_lockstep())

    def ended(self) -> bool:
        return any(b.trip_end for b in self.blocks)

    def ride(self):
        """The ride as the evaluation's figures want it: t, ay (mass centre), force, command."""
        blocks = [b for b in self.blocks if len(b.trip_time)]
        t = np.concatenate([np.asarray(b.trip_time) for b in blocks])
        ay = np.concatenate([np.asarray(b.y_ddot) for b in blocks])
        force = np.concatenate([np.asarray(b.force).reshape(-1, 4) for b in blocks])
        return SimpleNamespace(t=t, ay=ay, force=force, command=force)


def stream_qos_lockstep():
    from rclpy.qos import QoSProfile

    q = QoSProfile(depth=100000)
    q.reliability = LOCKSTEP_QOS.reliability
    q.history = LOCKSTEP_QOS.history
    q.durability = LOCKSTEP_QOS.durability
    return q


def test_lockstep_one_answer_per_sample_same_sequence_new_run_at_zero(start_node, rclpy_node, tmp_path):
    forces: list[GuideForce] = []
    sub = rclpy_node.create_subscription(GuideForce, 'guide/force', forces.append, LOCKSTEP_QOS)
    pub = rclpy_node.create_publisher(GuideSensors, 'guide/sensors', LOCKSTEP_QOS)
    ctl = start_node('hsehv_control', 'guide_controller', *ros_args('controller:=lqr'))
    bag = tmp_path / 'guide_bag'
    rec = start_node(
        'hsehv_analysis', 'recorder', *ros_args('topics:=[guide/sensors, guide/force]', f'output:={bag}')
    )
    assert rclpy_node.spin_until(
        lambda: (
            pub.get_subscription_count() >= 2
            and sub.get_publisher_count() >= 1
            and rclpy_node.count_subscribers('/guide/force') >= 2
        ),
        60.0,
    ), ctl.output() + rec.output()
    rng = np.random.default_rng(1)
    n = 150
    readings = [(rng.normal(0, 0.05), rng.normal(0, 0.02), rng.normal(0, 2e-4, 4)) for _ in range(n)]
    sent = []
    for run in range(2):
        for i, (ay, ath, gap) in enumerate(readings):
            msg = GuideSensors()
            stamp_ns = run * 10_000_000_000 + i * 1_000_000
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
            msg.header.frame_id = 'car_floor'
            msg.sequence = i
            msg.dt = 1e-3
            msg.car_height = 3.7 + 7.0 * i * 1e-3
            msg.car_speed = 7.0
            msg.ay, msg.atheta, msg.gap = float(ay), float(ath), gap
            sent.append((i, stamp_ns))
            before = len(forces)
            pub.publish(msg)
            assert rclpy_node.spin_until(lambda b=before: len(forces) > b, 30.0), (
                f'no answer to sample {i} of run {run}\n{ctl.output()}'
            )
    time.sleep(0.5)
    assert len(forces) == 2 * n  # exactly one answer per sample
    got = [(f.sequence, f.header.stamp.sec * 1_000_000_000 + f.header.stamp.nanosec) for f in forces]
    assert got == sent
    assert all(f.header.frame_id == 'car_floor' for f in forces)
    f = np.array([np.asarray(m.force) for m in forces])
    assert np.all(np.isfinite(f)) and np.max(np.abs(f)) <= 300.0
    assert np.max(np.abs(f)) > 1.0  # the LQG acts on these readings
    # sequence 0 started a new run: the same readings give the same answers
    np.testing.assert_array_equal(f[:n], f[n:])
    assert ctl.running()
    assert ctl.stop() == 0
    assert f'{2 * n} samples answered in 2 runs' in ctl.output()
    # the recorder keeps both lockstep topics, and the bag decodes with the new message types
    assert rec.stop() == 0, rec.output()
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        seen = {'/guide/sensors': [], '/guide/force': []}
        for c, _, raw in reader.messages():
            seen[c.topic].append(reader.deserialize(raw, c.msgtype))
    assert [m.sequence for m in seen['/guide/sensors']] == [i for i, _ in sent]
    assert [m.sequence for m in seen['/guide/force']] == [i for i, _ in sent]
    np.testing.assert_array_equal(np.array([m.force for m in seen['/guide/force']]), f)


def test_closed_loop_ride_through_the_graph_equals_the_in_process_evaluation(start_node, rclpy_node):
    states = States(rclpy_node, forces=True)
    sim = start_node('hsehv_sim', 'simulator', *plant_params())
    ctl = start_node('hsehv_control', 'guide_controller')
    # rail_profile waits for a car/state subscriber as *it* sees the graph; the simulator must have
    # matched ours too before the first block (volatile: a block sent before is not ours)
    assert rclpy_node.spin_until(lambda: states.sub.get_publisher_count() >= 1, 60.0), sim.output()
    time.sleep(0.5)
    rail = start_node('hsehv_sim', 'rail_profile', *rail_params())
    n = int(round(TRAVEL / SPEED / 1e-3)) + 1
    assert rclpy_node.spin_until(states.ended, 600.0), (
        f'{sum(len(b.trip_time) for b in states.blocks)} of {n} samples\n'
        f'{sim.output()[-3000:]}\n{ctl.output()[-2000:]}\n{rail.output()[-2000:]}'
    )
    time.sleep(1.0)
    ride = states.ride()
    assert ride.t.size == n
    assert all(b.active for b in states.blocks)
    assert sum(b.force_missing for b in states.blocks) == 0  # every sample answered
    log = sim.output()
    assert f'guide: {n} answered, 0 unanswered, 0 non-finite' in log, log[-2000:]
    commands = np.array([np.asarray(f.force) for f in states.forces])
    assert commands.shape[0] > 0.9 * n  # the test's own subscription may lose some (keep-last 100)
    assert np.all(np.abs(commands) <= 300.0)
    # the in-process evaluation of the same rail, seed, cars and actuator
    ref = evaluate(
        car=KLK2,
        plant=PLANT,
        controller='lqr',
        rail=make_rail('random', seed=SEED, travel=TRAVEL),
        speed=SPEED,
        travel=TRAVEL,
    )
    graph = ride_figures(ride)
    assert graph.a95 == pytest.approx(ref.active.a95, rel=0.01)
    assert graph.max_pkpk == pytest.approx(ref.active.max_pkpk, rel=0.01)
    np.testing.assert_allclose(ride.force, ref.active_ride.force, rtol=0, atol=1e-6)
    # and the active ride cuts the passive one by the bar
    assert 1.0 - graph.a95 / ref.passive.a95 >= 0.70, (graph.a95, ref.passive.a95)
    assert 1.0 - graph.max_pkpk / ref.passive.max_pkpk >= 0.60, (graph.max_pkpk, ref.passive.max_pkpk)
    assert np.max(np.abs(ride.force)) <= 300.0
    for node in (rail, ctl, sim):
        assert node.stop() == 0


def test_controller_killed_mid_trip_leaves_a_passive_car_and_a_warning(start_node, rclpy_node):
    states = States(rclpy_node)
    quality: list[RideQuality] = []
    rclpy_node.create_subscription(RideQuality, 'ride_quality', quality.append, 10)
    sim = start_node('hsehv_sim', 'simulator', *plant_params('answer_timeout:=0.4'))
    ctl = start_node('hsehv_control', 'guide_controller')
    # the answer timeouts after the kill pause car/imu; on a loaded machine longer than the
    # analyser's default silence (2 s), which then cut the run before the warning's trip ended
    ana = start_node('hsehv_analysis', 'analyser', *ros_args('guide_state_topic:=car/state', 'timeout:=60.0'))
    rail = start_node(
        'hsehv_sim',
        'rail_profile',
        *ros_args(
            'motion.travel:=20.0',
            'motion.speed:=3.0',
            'motion.dwell:=1.5',
            'time_scale:=100.0',
            'wait_for:=[shoe_excitation=1, car/imu=1, car/state=2, guide/sensors=1]',
            'wait_timeout:=120.0',
        ),
    )
    assert rclpy_node.spin_until(lambda: sum(len(b.trip_time) for b in states.blocks) >= 2000, 600.0), (
        f'{sim.output()[-2000:]}\n{ctl.output()[-2000:]}\n{rail.output()[-2000:]}'
    )
    ctl.proc.send_signal(signal.SIGKILL)  # no goodbye on DDS: the simulator must not wait for it
    ctl.proc.wait(10)
    killed_at = time.monotonic()
    assert rclpy_node.spin_until(states.ended, 300.0), sim.output()[-3000:]
    took = time.monotonic() - killed_at
    missing = sum(b.force_missing for b in states.blocks)
    total = sum(len(b.trip_time) for b in states.blocks)
    assert 0 < missing < total
    log = sim.output()
    assert 'rides passive' in log, log[-2000:]
    assert took < 120.0  # bounded: a few answer timeouts, then passive at full speed
    assert rclpy_node.spin_until(lambda: len(quality) >= 1, 120.0), ana.output()[-3000:]
    warnings = ' '.join(quality[0].warnings)
    assert 'active guide: at least' in warnings and 'rode passive' in warnings, warnings
    assert sim.running()
    for node in (rail, ana, sim):
        assert node.stop() == 0


@pytest.mark.parametrize(
    ('package', 'exe', 'params', 'needle'),
    [
        ('hsehv_control', 'guide_controller', ['force_limit:=0.0'], 'force_limit'),
        ('hsehv_control', 'guide_controller', ['force_limit:=-5.0'], 'force_limit'),
        ('hsehv_control', 'guide_controller', ['options.accel_weight:=.nan'], 'options.accel_weight'),
        ('hsehv_control', 'guide_controller', ['controller:=skyhook', 'options.gain:=-3.0'], 'gain'),
        ('hsehv_control', 'guide_controller', ['controller:=pid'], 'controller'),
        ('hsehv_control', 'guide_controller', ['controller:=map'], 'rail map'),
        (
            'hsehv_control',
            'guide_controller',
            ['controller:=lqr_map', 'rail_map:=/nonexistent.csv'],
            'nonexistent',
        ),
        ('hsehv_sim', 'simulator', ['active:=true', 'force_limit:=0.0'], 'force_limit'),
        ('hsehv_sim', 'simulator', ['active:=true', 'actuator_bandwidth:=0.0'], 'bandwidth'),
    ],
)
def test_bad_start_parameters_exit_2_with_one_line(executable, ros_env_for, package, exe, params, needle):
    rc, out = run_to_exit(executable, ros_env_for, package, exe, *params, timeout=60.0)
    lines = [line for line in out.splitlines() if line.strip()]
    assert rc == 2, out
    assert len(lines) == 1 and lines[0].startswith(f'{exe}: ') and needle in lines[0], out
    assert 'Traceback' not in out


def test_a_refused_answer_is_sent_once_the_writer_takes_it(ros_domain, capfd):
    """guide/force refused by its writer (the simulator behind): the controller waits and sends that
    answer once the writer takes it; every sample is answered once, in order, the wait said once.
    In one process (rclpy context of its own): the lockstep node and a probe that asks sample by sample."""
    from rclpy.executors import SingleThreadedExecutor

    from hsehv_control.nodes.guide_controller import GuideControllerNode

    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain, args=ros_args('controller:=skyhook'))
    node = GuideControllerNode(context=context)
    node.publisher = RefusingPublisher(node.publisher, at=lambda m: m.sequence == 5, times=3)
    probe = rclpy.create_node('probe', context=context)
    ask = probe.create_publisher(GuideSensors, 'guide/sensors', LOCKSTEP_QOS)
    answers: list[int] = []
    probe.create_subscription(GuideForce, 'guide/force', lambda m: answers.append(m.sequence), LOCKSTEP_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)

    def spin_until(predicate, timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end and not predicate():
            executor.spin_once(timeout_sec=0.01)
        return predicate()

    try:
        assert spin_until(
            lambda: ask.get_subscription_count() >= 1 and probe.count_publishers('guide/force') >= 1
        )
        for seq in range(20):
            msg = GuideSensors(sequence=seq, dt=1e-3, car_speed=7.0, gap=np.zeros(4))
            msg.header.stamp.nanosec = seq * 1_000_000
            ask.publish(msg)
            assert spin_until(lambda s=seq: len(answers) > s), (seq, answers)
    finally:
        node.close()
        executor.shutdown()
        for n in (probe, node):
            n.destroy_node()
        rclpy.shutdown(context=context)
    assert answers == list(range(20)) and node.publisher.left == 0
    err = capfd.readouterr().err
    assert err.count('guide/force: publish refused') == 1 and 'cannot publish data' in err, err
