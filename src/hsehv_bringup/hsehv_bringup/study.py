"""The paper's KLK2 study end to end over the ROS graph (``make demo``, ``ros2 run hsehv_bringup study``).

1. The initial design (Table 1) on a 7 m/s trip: recorded to MCAP, analysed live and from the bag.
2. The optimiser's ``~/optimise`` service with the paper's settings, progress shown while it runs.
3. The chosen design set on the simulator through its parameters; the trip rerun, recorded, analysed.
4. The load sweep 0..rated load for the chosen design (Table 4) through ``~/evaluate``.
5. A before/after table like Table 3, figures and a Markdown report in the output folder.

Every node runs as its own process, started from its installed executable; all are stopped at the
end, and the run fails if one is left.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np
import rclpy
from hsehv_msgs.action import Optimise as OptimiseAction
from hsehv_msgs.msg import CarState, OptimiseProgress, RideQuality
from hsehv_msgs.srv import AnalyseBag, Evaluate, Identify, Optimise
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import UInt64
from std_srvs.srv import Trigger

from hsehv_ros.qos import STREAM_QOS
from hsehv_sim.car import KLK2
from hsehv_sim.motion import JerkLimitedTrip

from . import active_case, ride_case
from .graph import Graph, GraphError, config_file
from .report import write_outputs
from .settings import StudyError, load_settings, search_fields


class StudyClient:
    """The study's own rclpy node: service clients, parameter clients and listeners."""

    def __init__(self):
        rclpy.init()
        self.node = rclpy.create_node('hsehv_study')
        n = self.node
        self.start_trip = n.create_client(Trigger, '/rail_profile/start_trip')
        self.optimise_srv = n.create_client(Optimise, '/optimiser/optimise')
        self.optimise_action = ActionClient(n, OptimiseAction, '/optimiser/optimise_action')
        self.evaluate_srv = n.create_client(Evaluate, '/optimiser/evaluate')
        self.analyse_bag = n.create_client(AnalyseBag, '/analyser/analyse_bag')
        self.identify_srv = n.create_client(Identify, '/optimiser/identify')
        self.set_sim = n.create_client(SetParameters, '/simulator/set_parameters')
        self.set_rail = n.create_client(SetParameters, '/rail_profile/set_parameters')
        self.ride_quality: list = []
        self.progress: list = []
        self.recorded = 0
        self.states: list = []
        n.create_subscription(RideQuality, '/ride_quality', self.ride_quality.append, 10)
        n.create_subscription(OptimiseProgress, '/optimiser/progress', self.progress.append, 100)
        n.create_subscription(UInt64, '/recorder/count', self._on_count, 10)
        n.create_subscription(CarState, '/car/state', self.states.append, STREAM_QOS)
        self.types = {
            'Optimise': Optimise,
            'Evaluate': Evaluate,
            'AnalyseBag': AnalyseBag,
            'SetParameters': SetParameters,
            'Trigger': Trigger,
        }
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(n)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _on_count(self, msg) -> None:
        self.recorded = int(msg.data)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown()

    def wait_for(self, predicate, timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                raise StudyError(f'timed out after {timeout:.0f} s waiting for {what}')
            time.sleep(0.05)

    def call(self, client, request, timeout: float, what: str):
        if not client.wait_for_service(timeout_sec=min(timeout, 30.0)):
            raise StudyError(f'service {client.srv_name} is not available ({what})')
        future = client.call_async(request)
        self.wait_for(future.done, timeout, what)
        if future.exception() is not None:
            raise StudyError(f'{what} failed: {future.exception()}')
        return future.result()

    def set_parameters(self, client, values: dict[str, float], what: str) -> None:
        params = [
            Parameter(
                name=k, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(v))
            )
            for k, v in values.items()
        ]
        req = self.types['SetParameters'].Request(parameters=params)
        res = self.call(client, req, 20.0, what)
        for p, r in zip(params, res.results):
            if not r.successful:
                raise StudyError(f'{what}: {p.name} refused: {r.reason}')


def trip_samples(trip: dict) -> int:
    """Samples of one trip as rail_profile publishes it (the same motion model, from the library)."""
    motion = JerkLimitedTrip(
        travel=trip['travel'],
        speed=trip['speed'],
        acceleration=trip['acceleration'],
        jerk=trip['jerk'],
        dwell=trip['dwell'],
    )
    return int(round(motion.duration * trip['sample_rate'])) + 1


def _say(msg: str) -> None:
    print(f'[study] {msg}', flush=True)


def run_trip(client: StudyClient, graph: Graph, name: str, out: Path, settings: dict) -> dict:
    """One recorded, live-analysed and bag-analysed trip; returns its results."""
    bag = out / 'bags' / name
    if bag.exists():
        import shutil

        shutil.rmtree(bag)
    bag.parent.mkdir(parents=True, exist_ok=True)
    rec = graph.start(
        'hsehv_analysis', 'recorder', topics=['car/imu', 'car/state'], output=str(bag), storage='mcap'
    )
    node = client.node
    client.wait_for(
        lambda: node.count_subscribers('/car/imu') >= 1 and node.count_subscribers('/car/state') >= 3,
        30.0,
        'the analyser and the recorder to subscribe to car/imu and car/state',
    )
    time.sleep(1.0)  # let both ends of every new pair match before the first sample
    seen, client.recorded = len(client.ride_quality), 0
    client.states.clear()
    started = client.call(client.start_trip, client.types['Trigger'].Request(), 10.0, 'start_trip')
    if not started.success:
        raise StudyError(f'rail_profile refused the trip: {started.message}')
    trip = settings['trip']
    samples = trip_samples(trip)
    blocks = math.ceil(samples / 10)
    wall = samples / trip['sample_rate'] / trip['time_scale']
    _say(f'{name}: {started.message}; about {wall:.0f} s')
    client.wait_for(
        lambda: len(client.ride_quality) > seen, 3 * wall + 60, f'the live RideQuality of trip {name}'
    )
    live = client.ride_quality[-1]
    client.wait_for(
        lambda: client.recorded >= samples + blocks,
        60.0,
        f'the recorder to write {samples} Imu samples and {blocks} CarState blocks (has {client.recorded})',
    )
    graph.stop(rec)
    # the study's own CarState subscription may lag the recorder's on a loaded machine: every block of
    # the trip, then one snapshot (a block arriving between two fields would misalign them)
    client.wait_for(lambda: len(client.states) >= blocks, 60.0, f'all {blocks} CarState blocks of the trip')
    states = list(client.states)

    res = client.call(
        client.analyse_bag, AnalyseBag.Request(path=str(bag), topic='/car/imu'), 120.0, 'analyse_bag'
    )
    if not res.success or not res.runs:
        raise StudyError(f'analyse_bag on {bag}: {res.message}')
    state = {
        k: np.concatenate([np.asarray(getattr(s, k)) for s in states])
        for k in ('trip_time', 'floor_acceleration', 'y_ddot', 'car_speed')
    }
    return {
        'name': name,
        'bag': bag,
        'samples': samples,
        'recorded': client.recorded,
        'live': live,
        'bag_result': res.runs[0],
        'state': state,
    }


OPTIMISE_TIMEOUT = 900.0
"""Longest optimisation the study waits for [s]; the goal is cancelled after it (or on Ctrl-C)."""


def optimise(client: StudyClient, settings: dict):
    """Send the study's settings as a goal of ``/optimiser/optimise_action``, printing the feedback
    (about once a second and at every phase change); returns the result."""
    goal = OptimiseAction.Goal(
        **search_fields(settings),
        objective=settings['optimise']['objective'],
        amplitude=settings['trip']['amplitude_left'],
        speed=settings['trip']['speed'],
        wavelength=settings['trip']['wavelength'],
    )
    last = {'phase': None, 'wall': 0.0}

    def show(feedback) -> None:
        p = feedback.feedback.progress
        if p.phase != last['phase'] or time.monotonic() - last['wall'] >= 1.0:
            last['phase'], last['wall'] = p.phase, time.monotonic()
            gen = (
                f' generation {p.generation}/{p.generations}, HV {p.hypervolume:.4g}' if p.generation else ''
            )
            _say(f'optimiser: {p.phase}{gen}, {p.evaluations} evaluations, {p.elapsed:.1f} s')

    action = client.optimise_action
    if not action.wait_for_server(timeout_sec=30.0):
        raise StudyError('action /optimiser/optimise_action is not available')
    sent = action.send_goal_async(goal, feedback_callback=show)
    client.wait_for(sent.done, 30.0, 'the optimiser to accept the goal')
    handle = sent.result()
    if not handle.accepted:
        raise StudyError('the optimiser rejected the goal')
    result = handle.get_result_async()
    try:
        client.wait_for(result.done, OPTIMISE_TIMEOUT, 'the optimisation')
    except BaseException:
        handle.cancel_goal_async()  # timed out or Ctrl-C: do not leave the run going
        raise
    res = result.result().result
    if not res.success:
        raise StudyError(f'optimise failed: {res.message}')
    return res


def evaluate(client: StudyClient, k: float, c: float, L: float, load: float = 0.0):
    res = client.call(
        client.evaluate_srv, Evaluate.Request(k=k, c=c, shoe_distance=L, load=load), 60.0, 'evaluate'
    )
    if not res.success:
        raise StudyError(f'evaluate k={k:g} c={c:g} L={L:g} load={load:g}: {res.message}')
    return res


def study(out: Path, settings: dict) -> dict:
    """Run the whole study; returns the summary written to ``out/summary.json``."""
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    trip = settings['trip']
    l2 = KLK2.l2
    design0 = {'k': KLK2.k, 'c': KLK2.c, 'L': KLK2.L}
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    graph = Graph(log_dir=out / 'logs', env=env)
    client = None
    try:
        rail_params = dict(
            sample_rate=float(trip['sample_rate']),
            time_scale=float(trip['time_scale']),
            auto_start=False,
            motion__type='trip',
            motion__travel=float(trip['travel']),
            motion__speed=float(trip['speed']),
            motion__acceleration=float(trip['acceleration']),
            motion__jerk=float(trip['jerk']),
            motion__dwell=float(trip['dwell']),
            profile__type='sine',
            profile__amplitude_left=float(trip['amplitude_left']),
            profile__wavelength=float(trip['wavelength']),
        )
        graph.start('hsehv_sim', 'simulator', config_file('hsehv_sim', 'simulator.yaml'))
        graph.start('hsehv_sim', 'rail_profile', config_file('hsehv_sim', 'rail_profile.yaml'), **rail_params)
        # The live analyser takes the simulator's CarState blocks (100 messages per simulated second
        # instead of 1000 Imu messages), so it keeps up faster than real time; the bags hold car/imu.
        graph.start(
            'hsehv_analysis',
            'analyser',
            config_file('hsehv_analysis', 'analyser.yaml'),
            sample_rate=float(trip['sample_rate']),
            topic='car/state',
            type='car_state',
        )
        graph.start(
            'hsehv_opt',
            'optimiser',
            config_file('hsehv_opt', 'optimiser.yaml'),
            objective=settings['optimise']['objective'],
            amplitude=float(trip['amplitude_left']),
            speed=float(trip['speed']),
            wavelength=float(trip['wavelength']),
            trip_travel=float(trip['travel']),
            trip_dt=1.0 / float(trip['sample_rate']),
        )
        client = StudyClient()
        for cl in (client.start_trip, client.evaluate_srv, client.analyse_bag):
            if not cl.wait_for_service(timeout_sec=60.0):
                dead = [f'{n.name}: {n.log.read_text()[-400:]}' for n in graph.nodes if not n.running()]
                raise StudyError(f'{cl.srv_name} did not come up; stopped nodes: {dead or "none"}')
        _say('graph up: rail_profile -> simulator -> analyser (+ recorder per trip), optimiser')
        before = run_trip(client, graph, 'before', out, settings)
        _say('optimising (LHS 30 + 10 true-model samples, response surface, NSGA-II)')
        opt = optimise(client, settings)
        ch = opt.chosen
        _say(
            f'chosen k={ch.k / 1e3:.2f} kN/m c={ch.c:.1f} N s/m L={ch.shoe_distance:.3f} m, d1 {ch.d1:.4f} '
            f'(verified {opt.chosen_d1_verified:.4f}) m/s^2, f1 {-ch.d2:.3f} Hz'
        )
        client.set_parameters(
            client.set_sim,
            {'k': ch.k, 'c': ch.c, 'l1': ch.shoe_distance - l2},
            'setting the chosen design on the simulator',
        )
        client.set_parameters(
            client.set_rail, {'shoe_l1': ch.shoe_distance - l2}, 'moving the upper shoes on rail_profile'
        )
        after = run_trip(client, graph, 'after', out, settings)
        designs = {'before': design0, 'after': {'k': ch.k, 'c': ch.c, 'L': ch.shoe_distance}}
        evals = {name: evaluate(client, d['k'], d['c'], d['L']) for name, d in designs.items()}
        sweep = [(load, evaluate(client, ch.k, ch.c, ch.shoe_distance, load)) for load in settings['loads']]
        summary = write_outputs(out, settings, designs, evals, before, after, opt, sweep)
        if settings.get('ride', {}).get('enabled', False):
            summary['ride'] = ride_case.run(client, out, settings)
            with open(out / 'report.md', 'a') as report:
                report.write('\n' + ride_case.report_section(summary['ride']))
        if settings.get('active', {}).get('enabled', False):
            identified = summary.get('ride', {}).get('identified')
            summary['active'] = active_case.run(client, graph, out, settings, identified)
            with open(out / 'report.md', 'a') as report:
                report.write('\n' + active_case.report_section(summary['active']))
    finally:
        if client is not None:
            client.close()
        left = graph.stop_all()
    summary['wall_s'] = round(time.monotonic() - t0, 1)
    summary['processes_left'] = [n.name for n in graph.nodes if n.running()]
    summary['unclean_stops'] = left
    (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    if summary['processes_left']:
        raise StudyError(f'nodes still running after SIGKILL: {summary["processes_left"]}')
    if left:
        _say(f'warning: nodes that did not stop cleanly on SIGINT (see their logs): {", ".join(left)}')
    return summary


def main(argv: list[str] | None = None) -> int:
    """``study [--out DIR] [--config FILE] [--generations N] [--time-scale X]``."""
    ap = argparse.ArgumentParser(prog='study', description=__doc__.splitlines()[0])
    ap.add_argument('--out', type=Path, default=Path('out'), help='output folder (%(default)s)')
    ap.add_argument('--config', type=Path, help='study settings YAML (default: installed config/study.yaml)')
    ap.add_argument('--generations', type=int, help='GA generations (default from the settings: 500)')
    ap.add_argument('--time-scale', type=float, help='simulated seconds per wall second')
    ap.add_argument(
        '--travel',
        type=float,
        help='trip height [m]; at least about 60 m so that a 7 m/s trip '
        'has a constant-speed region for the ISO metrics',
    )
    ap.add_argument(
        '--no-ride',
        action='store_true',
        help='skip the realistic case (ride, diagnose, identify, optimise from the ride)',
    )
    ap.add_argument(
        '--no-active',
        action='store_true',
        help='skip the active-guide case (the ride case car with guide controllers, in lockstep)',
    )
    args = ap.parse_args(argv)
    try:
        settings = load_settings(args.config)
        if args.no_ride and 'ride' in settings:
            settings['ride']['enabled'] = False
        if args.no_active and 'active' in settings:
            settings['active']['enabled'] = False
        if args.generations:
            settings['optimise']['generations'] = args.generations
        if args.time_scale:
            settings['trip']['time_scale'] = args.time_scale
        if args.travel:
            settings['trip']['travel'] = args.travel
        summary = study(args.out, settings)
    except (StudyError, GraphError) as exc:
        print(f'study: {exc}', file=sys.stderr)
        return 1
    print(summary['table'])
    _say(f'done in {summary["wall_s"]} s; report: {args.out / "report.md"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
