"""The optimiser node as an installed executable, driven over DDS (loopback, private domain)."""

from __future__ import annotations

import csv
import math
import subprocess
import time

import pytest

pytestmark = pytest.mark.ros

FAST = dict(generations=30, population=20)
LOADS = '[' + ', '.join(f'{5.0 * i:.1f}' for i in range(200)) + ']'
SLOW = [
    '-p',
    'objective:=iso_max_pp',
    '-p',
    'trip_travel:=1000.0',
    '-p',
    'max_refine:=100',
    '-p',
    'refine_samples:=1000',
    '-p',
    f'verify_loads:={LOADS}',
]
"""A node whose every phase can be made to last long: whole 1000 m trips per design (about 0.2 s
each), a refine loop of 1000 samples per iteration, a sweep of 200 loads."""


def _clients(node, proc, name='optimiser'):
    from hsehv_msgs.action import Optimise as OptimiseAction
    from hsehv_msgs.msg import OptimiseProgress
    from hsehv_msgs.srv import Evaluate, Optimise
    from rclpy.action import ActionClient
    from std_srvs.srv import Trigger

    clients = {
        'optimise': node.create_client(Optimise, f'/{name}/optimise'),
        'evaluate': node.create_client(Evaluate, f'/{name}/evaluate'),
        'cancel': node.create_client(Trigger, f'/{name}/cancel'),
    }
    progress: list = []
    node.create_subscription(OptimiseProgress, f'/{name}/progress', progress.append, 1000)
    ok = node.spin_until(lambda: all(c.service_is_ready() for c in clients.values()), 30.0)
    assert ok, f'services did not appear; node output:\n{proc.output()}'
    # A service can be "ready" for the client before the server has matched the client's response
    # reader (DDS discovery is not symmetric): a request sent then is served and its answer lost
    # (seen once in a full run: "no answer in time" for a refused path). One answered round trip per
    # client, each a request the node refuses at once, before the tests' own requests.
    warm = [
        (clients['optimise'], Optimise.Request(population=3)),
        (clients['evaluate'], Evaluate.Request(k=-1.0)),
        (clients['cancel'], Trigger.Request()),
    ]
    for client, request in warm:
        for _ in range(10):
            if node.spin_until(client.call_async(request).done, 3.0):
                break
        else:
            pytest.fail(f'{client.srv_name}: no answer to 10 requests\n{proc.output()}')
    clients['action'] = ActionClient(node, OptimiseAction, f'/{name}/optimise_action')
    assert clients['action'].wait_for_server(timeout_sec=20.0), (
        f'no /{name}/optimise_action\n' + proc.output()
    )
    node.progress = progress
    node.proc = proc
    node.optimiser_name = name
    return node, clients


@pytest.fixture
def fresh_optimiser(start_node, rclpy_node):
    """A node of its own that has not optimised yet (no surrogate fitted)."""
    return _clients(rclpy_node, start_node('hsehv_opt', 'optimiser'))


@pytest.fixture(scope='module')
def shared_optimiser(module_start_node, module_rclpy_node):
    # a name of its own: tests that start their own optimiser run beside it
    proc = module_start_node('hsehv_opt', 'optimiser', '--ros-args', '-r', '__node:=shared_optimiser')
    return _clients(module_rclpy_node, proc, 'shared_optimiser')


@pytest.fixture
def optimiser(shared_optimiser):
    """The node with its defaults, clients of its services and action, the progress topic: one node
    for the module's tests (each starts with an idle node and an empty progress list), so that every
    test after the first also shows that the node kept serving after what the others sent it."""
    from std_srvs.srv import Trigger

    node, cl = shared_optimiser
    assert node.proc.proc.poll() is None, node.proc.output()[-2000:]
    node.progress.clear()
    yield node, cl
    # idle for the next test: a run a failed test left behind is cancelled
    res = call(node, cl['cancel'], Trigger.Request(), timeout=30.0)
    if res.success:
        time.sleep(1.0)


@pytest.fixture
def writing_optimiser(start_node, rclpy_node, tmp_path):
    """The node with one folder a request may write its Pareto CSV in: ``tmp_path / 'allowed'``."""
    allowed = tmp_path / 'allowed'
    allowed.mkdir()
    proc = start_node('hsehv_opt', 'optimiser', '--ros-args', '-p', f'pareto_dirs:=["{allowed}"]')
    node, clients = _clients(rclpy_node, proc)
    node.allowed = allowed
    return node, clients


@pytest.fixture
def slow_optimiser(start_node, rclpy_node):
    return _clients(rclpy_node, start_node('hsehv_opt', 'optimiser', '--ros-args', *SLOW))


def call(node, client, request, timeout=30.0):
    fut = client.call_async(request)
    assert node.spin_until(fut.done, timeout), 'no answer in time'
    return fut.result()


def optimise_request(**fields):
    from hsehv_msgs.srv import Optimise

    req = Optimise.Request()
    req.seed = -1
    for k, v in fields.items():
        setattr(req, k, v)
    return req


def goal(**fields):
    from hsehv_msgs.action import Optimise as OptimiseAction

    g = OptimiseAction.Goal()
    g.seed = -1
    for k, v in fields.items():
        setattr(g, k, v)
    return g


def test_optimise_thinned_front_csv_and_throttled_progress(writing_optimiser):
    node, cl = writing_optimiser
    path = node.allowed / 'front.csv'
    res = call(
        node,
        cl['optimise'],
        optimise_request(generations=1500, population=20, pareto_csv=str(path)),
        timeout=120.0,
    )
    assert res.success, res.message
    assert 2e5 <= res.chosen.k <= 5e5 and 6.4 <= res.chosen.shoe_distance <= 6.7
    assert res.chosen.d2 == pytest.approx(-math.sqrt(4 * res.chosen.k / 1535.0) / (2 * math.pi))
    assert abs(res.chosen_d1_verified - res.chosen.d1) < 0.05
    assert res.r2_test > 0.9 and len(res.coefficients) == 10
    assert res.coefficient_names[0] == 'k^2' and len(res.reference_point) == 2
    assert res.evaluations == 1500 * 20 and res.true_evaluations >= 40 and res.hypervolume > 0
    # at most max_pareto = 100 designs, evenly thinned along d1; the whole front in the CSV
    rows = list(csv.DictReader(path.open()))
    assert len(rows) == res.pareto_size > 100 and len(res.pareto) == 100, (len(rows), res.pareto_size)
    d1 = [d.d1 for d in res.pareto]
    assert d1 == sorted(d1)
    assert float(rows[0]['d1_m_s2']) == d1[0] and float(rows[-1]['d1_m_s2']) == d1[-1]
    assert str(path) in res.message
    ks = [d.k for d in res.pareto]
    assert min(ks) <= res.chosen.k <= max(ks)
    # progress: every phase in order, at most 10 reports per second within a phase
    assert node.spin_until(lambda: any(p.phase == 'done' for p in node.progress), 10.0)
    phases = [p.phase for p in node.progress]
    assert [ph for i, ph in enumerate(phases) if i == 0 or phases[i - 1] != ph] == [
        'sampling',
        'fitting',
        'searching',
        'verifying',
        'done',
    ]
    search = [p for p in node.progress if p.phase == 'searching']
    stamps = [p.header.stamp.sec + p.header.stamp.nanosec * 1e-9 for p in search]
    assert len(search) >= 3 and min(b - a for a, b in zip(stamps, stamps[1:])) >= 0.095
    gens = [p.generation for p in search[1:]]
    assert gens == sorted(gens) and 0 < gens[0] and gens[-1] <= 1500
    # after the search its totals stay (a 'done, 0 evaluations' line in the study was a wrong number)
    done = next(p for p in node.progress if p.phase == 'done')
    assert done.evaluations == res.evaluations and done.hypervolume > 0
    assert all(p.evaluations == 0 for p in node.progress if p.phase in ('sampling', 'fitting'))


def test_long_run_evaluate_during_it_second_refused_and_cancel(fresh_optimiser):
    from hsehv_msgs.srv import Evaluate
    from std_srvs.srv import Trigger

    node, cl = fresh_optimiser
    long_fut = cl['optimise'].call_async(optimise_request(generations=1_000_000, population=20))
    assert node.spin_until(
        lambda: any(p.phase == 'searching' and p.generation > 2 for p in node.progress), 60.0
    ), node.proc.output()
    ev = Evaluate.Request(k=3e5, c=2000.0, shoe_distance=6.5, load=0.0)
    eres = call(node, cl['evaluate'], ev, timeout=20.0)
    assert eres.success and eres.d1_true > 0 and 'no surrogate fitted yet' in eres.message
    assert eres.f1_coupled < eres.f1_decoupled
    second = call(node, cl['optimise'], optimise_request(**FAST), timeout=20.0)
    assert not second.success and 'already running' in second.message
    refused = cl['action'].send_goal_async(goal(**FAST))
    assert node.spin_until(refused.done, 20.0)
    got = refused.result().get_result_async()
    assert node.spin_until(got.done, 20.0)
    assert not got.result().result.success and 'already running' in got.result().result.message
    assert not long_fut.done()
    cres = call(node, cl['cancel'], Trigger.Request(), timeout=20.0)
    assert cres.success
    assert node.spin_until(long_fut.done, 20.0)
    assert not long_fut.result().success and 'cancelled while searching' in long_fut.result().message
    assert node.spin_until(lambda: any(p.phase == 'cancelled' for p in node.progress), 5.0)
    again = call(node, cl['cancel'], Trigger.Request())
    assert not again.success and 'no optimisation' in again.message


def test_action_goal_feedback_and_result(optimiser):
    from action_msgs.msg import GoalStatus

    node, cl = optimiser
    feedback: list = []
    sent = cl['action'].send_goal_async(goal(**FAST, max_pareto=7), feedback_callback=feedback.append)
    assert node.spin_until(sent.done, 20.0) and sent.result().accepted
    fut = sent.result().get_result_async()
    assert node.spin_until(fut.done, 120.0), node.proc.output()
    res = fut.result()
    assert res.status == GoalStatus.STATUS_SUCCEEDED, res.result.message
    assert res.result.success and len(res.result.pareto) == min(7, res.result.pareto_size)
    assert res.result.chosen_d1_verified > 0 and res.result.r2_test > 0.9
    # feedback and result travel on different channels: the last feedback may come after the result
    assert node.spin_until(lambda: feedback and feedback[-1].feedback.progress.phase == 'done', 10.0)
    phases = [f.feedback.progress.phase for f in feedback]
    assert 'sampling' in phases and 'searching' in phases


PHASES = {
    'sampling': dict(train_samples=2000),
    'fitting': dict(train_samples=10, test_samples=2, r2_threshold=1.0),
    'searching': dict(
        train_samples=10, test_samples=2, r2_threshold=0.01, generations=1_000_000, population=20
    ),
    'verifying': dict(train_samples=10, test_samples=2, r2_threshold=0.01, generations=20, population=20),
}


@pytest.mark.slow
@pytest.mark.parametrize('phase', list(PHASES))
def test_action_cancel_in_every_phase(slow_optimiser, phase):
    """The goal is cancelled in the given phase; the result comes back cancelled at once (the
    uncancelled phase would go on for a minute or more). The latency is printed (-s)."""
    from action_msgs.msg import GoalStatus

    node, cl = slow_optimiser
    feedback: list = []
    sent = cl['action'].send_goal_async(goal(**PHASES[phase]), feedback_callback=feedback.append)
    assert node.spin_until(sent.done, 20.0) and sent.result().accepted
    handle = sent.result()
    assert node.spin_until(lambda: any(f.feedback.progress.phase == phase for f in feedback), 120.0), (
        [f.feedback.progress.phase for f in feedback],
        node.proc.output()[-2000:],
    )
    time.sleep(0.5)  # well inside the phase
    t0 = time.monotonic()
    cancel = handle.cancel_goal_async()
    result = handle.get_result_async()
    assert node.spin_until(result.done, 20.0), node.proc.output()[-2000:]
    print(f'[cancel] action, {phase}: result after {time.monotonic() - t0:.3f} s')
    assert node.spin_until(cancel.done, 5.0) and len(cancel.result().goals_canceling) == 1
    res = result.result()
    assert res.status == GoalStatus.STATUS_CANCELED, res.result.message
    assert not res.result.success and f'cancelled while {phase}' in res.result.message
    assert node.proc.proc.poll() is None


@pytest.mark.slow
def test_service_cancel_during_sampling(slow_optimiser):
    from std_srvs.srv import Trigger

    node, cl = slow_optimiser
    fut = cl['optimise'].call_async(optimise_request(train_samples=2000))
    assert node.spin_until(lambda: any(p.phase == 'sampling' for p in node.progress), 60.0)
    time.sleep(0.5)
    t0 = time.monotonic()
    assert call(node, cl['cancel'], Trigger.Request()).success
    assert node.spin_until(fut.done, 20.0), 'the run went on after ~/cancel'
    print(f'[cancel] service, sampling: response after {time.monotonic() - t0:.3f} s')
    assert not fut.result().success and 'cancelled while sampling' in fut.result().message


def test_progress_keeps_up_with_a_default_qos_subscriber(optimiser):
    """What `ros2 topic echo /optimiser/progress` does: reliable, keep-last 10."""
    from hsehv_msgs.msg import OptimiseProgress
    from rclpy.qos import QoSProfile

    node, cl = optimiser
    echo: list = []
    node.create_subscription(
        OptimiseProgress, f'/{node.optimiser_name}/progress', echo.append, QoSProfile(depth=10)
    )
    time.sleep(1.0)  # both new subscriptions matched before the run
    node.progress.clear()  # nothing of an earlier test's run
    res = call(node, cl['optimise'], optimise_request(generations=800, population=20), timeout=120.0)
    assert res.success, res.message
    assert node.spin_until(lambda: echo and echo[-1].phase == 'done', 10.0)
    assert [p.generation for p in echo] == [p.generation for p in node.progress]


INVALID = [
    (dict(lower=[5e5, 500.0, 6.4], upper=[2e5, 5000.0, 6.7]), 'reversed'),
    (dict(lower=[2e5, 500.0, 6.4], upper=[2e5, 5000.0, 6.7]), 'empty'),
    (dict(lower=[2e5, 500.0, 6.4]), 'both lower and upper'),
    (dict(lower=[2e5, 500.0, 6.4], upper=[1e30, 5000.0, 6.7]), 'upper bound of k'),
    (dict(population=3), 'population'),
    (dict(population=1), 'population'),
    (dict(mass=float('nan')), 'finite'),
    (dict(speed=float('inf')), 'finite'),
    (dict(algorithm='ga'), 'unknown algorithm'),
    (dict(objective='rms'), 'unknown objective'),
    (dict(surrogate='kriging'), 'unknown surrogate'),
    (dict(weight=1.5), 'weight'),
    (dict(weight=-0.2), 'weight'),
    (dict(train_samples=5), 'train_samples'),
    (dict(wavelength=1e-9), 'wavelength: 1e-09 is outside'),
    (dict(generations=10_000_000), 'generations: 10000000 is outside'),
    (dict(max_pareto=10_000_000), 'max_pareto'),
    (dict(pareto_csv='/tmp/front.csv'), 'allows no folder for it (parameter pareto_dirs)'),
    (dict(ride_path='/nonexistent/ride.mcap'), 'no such file'),
    (dict(ride_path='/dev/null'), 'not a regular file'),
    (dict(ride_topic='/car/imu'), 'ride_topic needs ride_path'),
]


def test_invalid_requests_refused_and_node_keeps_serving(optimiser, tmp_path):
    """Every invalid request gets success = false with its reason; the node keeps serving."""
    from hsehv_msgs.srv import Evaluate

    node, cl = optimiser
    for fields, reason in INVALID:
        res = call(node, cl['optimise'], optimise_request(**fields))
        assert not res.success and reason in res.message, (fields, res.message)
        assert res.message.startswith('invalid request: '), res.message
    ev = call(node, cl['evaluate'], Evaluate.Request(k=3e5, c=2000.0, shoe_distance=6.5, load=0.0))
    assert ev.success and ev.d1_true > 0  # (d1_surrogate: NaN until the node has optimised once)
    for k, c, L, load, needle in (
        (3e5, 2000.0, 2.0, 0.0, 'l2'),
        (-1.0, 2000.0, 6.5, 0.0, 'k must be'),
        (1e30, 2000.0, 6.5, 0.0, 'k must be'),
        (3e5, -1.0, 6.5, 0.0, 'c must be'),
        (3e5, 2000.0, 6.5, float('nan'), 'load must be'),
    ):
        bad = call(node, cl['evaluate'], Evaluate.Request(k=k, c=c, shoe_distance=L, load=load))
        assert not bad.success and needle in bad.message, (k, c, L, load, bad.message)
        assert math.isnan(bad.d1_true)
    assert node.proc.proc.poll() is None


def test_pareto_csv_refused_by_default(optimiser, tmp_path):
    """With the default pareto_dirs: [] a request may write no file at all, even an existing one."""
    node, cl = optimiser
    existing = tmp_path / 'mine.csv'
    existing.write_text('a,b\n1,2\n')
    for target in (existing, tmp_path / 'new.csv'):
        res = call(node, cl['optimise'], optimise_request(**FAST, pareto_csv=str(target)))
        assert not res.success and 'pareto_dirs' in res.message, res.message
    assert existing.read_text() == 'a,b\n1,2\n' and not (tmp_path / 'new.csv').exists()


def test_pareto_csv_only_new_files_inside_the_allowed_folder(writing_optimiser, tmp_path):
    """Inside pareto_dirs only, after .. and symlinks are resolved; never over an existing file."""
    node, cl = writing_optimiser
    allowed = node.allowed
    outside = tmp_path / 'outside'
    outside.mkdir()
    existing = allowed / 'existing.csv'
    existing.write_text('k,c\n1,2\n')
    victim = outside / 'victim.csv'
    victim.write_text('keep\n')
    (allowed / 'link.csv').symlink_to(victim)
    (allowed / 'dangling.csv').symlink_to(outside / 'created.csv')
    (allowed / 'sub').symlink_to(outside, target_is_directory=True)
    (allowed / 'dir.csv').mkdir()
    cases = [
        (existing, 'exists, and overwriting is not allowed'),
        (allowed / '..' / 'outside' / 'new.csv', 'outside the allowed directories'),
        (allowed / '..' / 'escape.csv', 'outside the allowed directories'),
        (allowed / 'link.csv', 'outside the allowed directories'),
        (allowed / 'dangling.csv', 'outside the allowed directories'),
        (allowed / 'sub' / 'new.csv', 'outside the allowed directories'),
        (allowed / 'dir.csv', 'not a regular file'),
        (allowed / 'front.txt', '.csv'),
        (allowed / 'missing' / 'front.csv', 'does not exist'),
    ]
    for path, reason in cases:
        res = call(node, cl['optimise'], optimise_request(**FAST, pareto_csv=str(path)))
        assert not res.success and reason in res.message, (path, res.message)
        assert res.message.startswith('invalid request: '), res.message
    # the action takes the same rule
    sent = cl['action'].send_goal_async(goal(**FAST, pareto_csv=str(existing)))
    assert node.spin_until(sent.done, 20.0) and sent.result().accepted
    fut = sent.result().get_result_async()
    assert node.spin_until(fut.done, 60.0), node.proc.output()
    result = fut.result().result
    assert not result.success and 'overwriting is not allowed' in result.message, result.message
    assert existing.read_text() == 'k,c\n1,2\n' and victim.read_text() == 'keep\n'
    assert not (outside / 'created.csv').exists() and not (outside / 'new.csv').exists()
    assert not (tmp_path / 'escape.csv').exists()
    # a new file inside the folder is written
    new = allowed / 'front.csv'
    res = call(node, cl['optimise'], optimise_request(**FAST, pareto_csv=str(new)), timeout=120.0)
    assert res.success, res.message
    assert len(list(csv.DictReader(new.open()))) == res.pareto_size > 0


def test_pareto_overwrite_allowed_by_the_operator(start_node, rclpy_node, tmp_path):
    proc = start_node(
        'hsehv_opt',
        'optimiser',
        '--ros-args',
        '-p',
        f'pareto_dirs:=["{tmp_path}"]',
        '-p',
        'pareto_overwrite:=true',
    )
    node, cl = _clients(rclpy_node, proc)
    existing = tmp_path / 'front.csv'
    existing.write_text('old\n')
    res = call(node, cl['optimise'], optimise_request(**FAST, pareto_csv=str(existing)), timeout=120.0)
    assert res.success, res.message
    assert len(list(csv.DictReader(existing.open()))) == res.pareto_size > 0


@pytest.mark.parametrize(
    ('params', 'needle'),
    [
        (['objective:=rms'], 'objective'),
        (['population:=2'], 'population'),
        (['crossover:=often'], 'crossover'),
        (['objective:=iso_max_pp', 'trip_travel:=5000.0', 'trip_dt:=0.0001'], 'samples'),
        (['lower:=[6e5, 500.0, 6.4]'], 'reversed'),
    ],
)
def test_bad_start_parameters_exit_2_with_one_line(executable, ros_env_for, params, needle):
    args = [str(executable('hsehv_opt', 'optimiser')), '--ros-args']
    for p in params:
        args += ['-p', p]
    proc = subprocess.run(args, env=ros_env_for, capture_output=True, text=True, timeout=60)
    out = (proc.stdout + proc.stderr).strip()
    assert proc.returncode == 2, out
    assert len(out.splitlines()) == 1 and out.startswith('optimiser: ') and needle in out, out


def test_integer_for_float_parameter_and_unknown_name(start_node, rclpy_node):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    proc = start_node('hsehv_opt', 'optimiser', '--ros-args', '-p', 'speed:=6', '-p', 'generatons:=10')
    node, _ = _clients(rclpy_node, proc)
    assert node.spin_until(lambda: 'unknown parameter generatons ignored' in proc.output(), 10.0), (
        proc.output()
    )
    client = node.create_client(SetParameters, '/optimiser/set_parameters')
    req = SetParameters.Request(
        parameters=[
            Parameter(
                name='amplitude', value=ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=0)
            )
        ]
    )
    res = call(node, client, req).results[0]
    assert not res.successful and 'amplitude' in res.reason  # 0 m is outside its range
    req.parameters[0].name, req.parameters[0].value.integer_value = 'rated_load', 1200
    assert call(node, client, req).results[0].successful


TUNE = dict(controller='skyhook', speed=5.0, tune_travel=20.0, population=6, generations=2, seed=3)
"""A tiny tuning of the skyhook controller: 6 x 2 rides of 4 s at 5 m/s over the node's sine rail."""


def test_service_tunes_a_controller(optimiser):
    import json

    node, cl = optimiser
    res = call(node, cl['optimise'], optimise_request(**TUNE, force_limit=200.0), timeout=600.0)
    assert res.success, res.message + node.proc.output()[-2000:]
    assert res.pareto and len(res.pareto_force) == len(res.pareto) == res.pareto_size
    assert all(0.0 < f < 0.99 * 200.0 for f in res.pareto_force)
    assert all(d.d1 > 0 and math.isnan(d.d2) for d in res.pareto)
    assert res.pareto[0].k == pytest.approx(1.0e5) and res.pareto[0].shoe_distance == pytest.approx(6.5)
    opts = json.loads(res.controller_options)
    assert opts['controller'] == 'skyhook' and opts['units'] == {'gain': 'N s/m'}
    assert len(opts['front']) == len(res.pareto) and opts['chosen']['gain'] > 0
    assert res.chosen.d1 == res.chosen_d1_verified and res.chosen.d1 < opts['passive_m_s2']
    assert res.evaluations >= 12 and 'skyhook tuned: gain =' in res.message
    # the front runs from low force to low vibration
    assert sorted(res.pareto_force, reverse=True) == list(res.pareto_force)
    phases = {m.phase for m in node.progress}
    assert node.spin_until(lambda: any(m.phase == 'done' for m in node.progress), 10.0), phases
    assert 'searching' in phases


def test_action_tunes_a_controller_with_feedback_and_shoes(optimiser):
    import json

    from action_msgs.msg import GoalStatus

    node, cl = optimiser
    feedback: list = []
    fields = dict(TUNE, tune_shoes=True, force_objective='rms')
    sent = cl['action'].send_goal_async(goal(**fields), feedback_callback=feedback.append)
    assert node.spin_until(sent.done, 20.0) and sent.result().accepted
    fut = sent.result().get_result_async()
    assert node.spin_until(fut.done, 600.0), node.proc.output()[-2000:]
    res = fut.result()
    assert res.status == GoalStatus.STATUS_SUCCEEDED, res.result.message
    opts = json.loads(res.result.controller_options)
    assert opts['variables'] == ['gain', 'k', 'c'] and opts['effort'] == 'rms'
    assert opts['units']['k'] == 'N/m' and len(res.result.pareto_force) == len(res.result.pareto)
    assert [d.k for d in res.result.pareto] == pytest.approx([m['k'] for m in opts['front']])
    assert node.spin_until(lambda: feedback and feedback[-1].feedback.progress.phase == 'done', 10.0)
    gens = [f.feedback.progress.generation for f in feedback if f.feedback.progress.phase == 'searching']
    assert max(gens) >= 1


@pytest.mark.parametrize(
    ('fields', 'needle'),
    [
        (dict(controller='pid'), "unknown controller 'pid'"),
        (dict(controller='none'), 'unknown controller'),
        (dict(controller='lqr', force_objective='max'), 'force_objective'),
        (dict(controller='lqr', force_limit=float('nan')), 'force_limit must be finite'),
        (dict(controller='lqr', tune_travel=10.0), 'tune_travel 10 m'),
        (dict(controller='lqr', objective='paper_pp'), 'objective must be iso_a95 or iso_max_pp'),
    ],
)
def test_bad_controller_requests_refused_and_node_keeps_serving(optimiser, fields, needle):
    node, cl = optimiser
    res = call(node, cl['optimise'], optimise_request(**fields))
    assert not res.success and needle in res.message, res.message
    assert not res.pareto and not res.controller_options
    ok = call(node, cl['optimise'], optimise_request(**FAST))
    assert ok.success and not ok.controller_options and not ok.pareto_force, ok.message


def test_a_tuning_without_a_stable_design_within_the_limit_is_refused(optimiser):
    """A 1 N limit: every skyhook design saturates, the tuning has no feasible member."""
    node, cl = optimiser
    res = call(node, cl['optimise'], optimise_request(**TUNE, force_limit=1.0), timeout=600.0)
    assert not res.success and 'no feasible design' in res.message, res.message
    assert node.proc.proc.poll() is None


def test_cancel_a_controller_tuning(optimiser):
    from action_msgs.msg import GoalStatus

    node, cl = optimiser
    feedback: list = []
    fields = dict(TUNE, population=40, generations=50)
    sent = cl['action'].send_goal_async(goal(**fields), feedback_callback=feedback.append)
    assert node.spin_until(sent.done, 20.0) and sent.result().accepted
    handle = sent.result()
    assert node.spin_until(lambda: any(f.feedback.progress.phase == 'searching' for f in feedback), 60.0)
    cancel = handle.cancel_goal_async()
    result = handle.get_result_async()
    assert node.spin_until(result.done, 60.0), node.proc.output()[-2000:]
    assert node.spin_until(cancel.done, 5.0)
    res = result.result()
    assert res.status == GoalStatus.STATUS_CANCELED, res.result.message
    assert 'cancelled' in res.result.message and node.proc.proc.poll() is None
