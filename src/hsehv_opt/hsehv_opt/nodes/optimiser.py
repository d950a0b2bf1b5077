"""optimiser node: the hsehv_opt workflow behind a ROS 2 action and services.

* Action ``~/optimise_action`` (hsehv_msgs/action/Optimise): goal = the Optimise request, feedback =
  progress, result = the Optimise response. Cancelling the goal stops the run within 0.5 s in every
  phase (sampling, fitting, searching, verifying).
* Service ``~/optimise`` (hsehv_msgs/srv/Optimise): the same run as a service call.
* Service ``~/cancel`` (std_srvs/srv/Trigger): stops the running optimisation (service or action)
  within the same bound.
* Service ``~/evaluate`` (hsehv_msgs/srv/Evaluate): one design by the true model and the last surrogate.
* Service ``~/identify`` (hsehv_msgs/srv/Identify) and ``ride_path`` in ``~/optimise`` and the action:
  identify the car measured in a recording, then optimise that car under the identified rail
  (:mod:`hsehv_opt.nodes.ride_services`).
* ``controller`` in ``~/optimise`` and the action: tune that active-guide controller instead
  (:mod:`hsehv_opt.nodes.control_tuning`): the front in ``pareto`` and ``pareto_force``, the tuned
  options in ``controller_options``.
* Topic ``~/progress`` (hsehv_msgs/msg/OptimiseProgress, reliable, volatile, depth 100): every phase
  change and at most 10 reports per second in between.

One run at a time: a request while one runs is refused (success = false), never mixed. Zero or empty
request fields take the node's parameters (defaults in config/optimiser.yaml); the others are checked
against the same ranges as the parameters. The response holds at most ``max_pareto`` designs, evenly
thinned along d1 (``pareto_size`` gives the whole count); ``pareto_csv`` writes the whole front to a
new CSV file inside a folder of ``pareto_dirs`` (none by default: refused), over an existing file only
with ``pareto_overwrite``. A result that cannot be trusted (negative or non-finite d1, R^2 far below
the threshold) is returned with success = false and the reason.

Services and the action sit in a reentrant callback group on a multi-threaded executor, so evaluate
and cancel are answered while an optimisation runs. New requests that run the workflow (e.g. an
identification) register in :meth:`OptimiserNode._serve` and share :class:`RunSlot`.
"""

from __future__ import annotations

import csv
import math
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import fields
from pathlib import Path

import numpy as np
from hsehv_msgs.action import Optimise as OptimiseAction
from hsehv_msgs.msg import Design, OptimiseProgress
from hsehv_msgs.srv import Evaluate, Optimise
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from hsehv_core.text import one_line
from hsehv_opt.config import NODE_ONLY_KEYS, REQUEST_FIELDS, OptimiserConfig, from_mapping
from hsehv_opt.errors import CancelledError, InvalidInputError, OptimiserError
from hsehv_opt.evaluation import WorkerProcess
from hsehv_opt.nodes import control_tuning
from hsehv_opt.nodes.ride_services import RideServices
from hsehv_opt.objectives import OBJECTIVES, natural_frequencies
from hsehv_opt.workflow import check_work, evaluate_design, run
from hsehv_ros.entry import run as run_node, trace
from hsehv_ros.parameters import ParameterError, Parameters, Spec, check
from hsehv_ros.paths import PathRefused, check_writable, open_new
from hsehv_sim.car import CAR_RANGES, SHOE_DISTANCE_RANGE, car_range

PROGRESS_PERIOD = 0.1
"""Shortest wall time between two progress reports of one phase [s] (at most 10 per second)."""
PROGRESS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
"""~/progress: reliable, volatile, depth 100 (`ros2 topic echo` with its defaults keeps up)."""
CLOSE_WAIT = 1.5
"""Longest wait of a shutdown for the running optimisation to stop [s]."""

K_RANGE = CAR_RANGES['k']
C_RANGE = CAR_RANGES['c']
L_RANGE = SHOE_DISTANCE_RANGE
"""Ranges of k [N/m], c [N s/m] and L [m] for bounds and evaluated designs: the simulator's
(:data:`hsehv_sim.car.CAR_RANGES`, the table the simulator node's parameters use)."""

SPECS = (
    Spec(name='lower', description='lower bounds of k, c, L', unit='N/m, N s/m, m'),
    Spec(name='upper', description='upper bounds of k, c, L', unit='N/m, N s/m, m'),
    Spec(
        name='mass',
        description='empty car mass m',
        unit='kg',
        **car_range('m'),
    ),
    Spec(
        name='inertia',
        description='moment of inertia J',
        unit='kg m^2',
        **car_range('J'),
    ),
    Spec(
        name='rated_load',
        description='rated load for the eq 21 constraints',
        unit='kg',
        **car_range('load'),
    ),
    Spec(
        name='lower_shoe_distance',
        description='l2, mass centre to lower shoes (l1 = L - l2)',
        unit='m',
        **car_range('l2'),
    ),
    Spec(name='speed', description='rated speed', unit='m/s', low=0.01, high=30.0),
    Spec(name='amplitude', description='rail deviation amplitude A1', unit='m', low=1.0e-6, high=0.1),
    Spec(name='wavelength', description='rail profile wavelength', unit='m', low=0.01, high=100.0),
    Spec(
        name='min_frequency',
        description='eq 21 frequency threshold at full load',
        unit='Hz',
        low=0.0,
        high=100.0,
    ),
    Spec(name='objective', description='d1 definition', choices=OBJECTIVES),
    Spec(name='coupled_frequencies', description='use coupled instead of eq 17 natural frequencies'),
    Spec(name='use_d3', description='keep d3 = -f2 as a third objective (no eq 32 reduction)'),
    Spec(name='duration', description='paper_pp simulation window', unit='s', low=1.0e-3, high=1.0e4),
    Spec(name='dt', description='paper_pp time step', unit='s', low=1.0e-6, high=1.0),
    Spec(name='start', description='paper_pp initial state', choices=('rest', 'steady')),
    Spec(
        name='trip_travel',
        description='travel of the whole trip simulated for the ISO objectives',
        unit='m',
        low=1.0,
        high=5000.0,
    ),
    Spec(name='trip_dt', description='time step of that trip simulation', unit='s', low=1.0e-5, high=0.01),
    Spec(name='train_samples', description='Latin hypercube training samples', unit='1', low=10, high=2000),
    Spec(name='test_samples', description='Latin hypercube test samples', unit='1', low=0, high=2000),
    Spec(
        name='surrogate',
        description='response surface, with RBF correction, or auto',
        choices=('rsm', 'rsm_rbf', 'auto'),
    ),
    Spec(
        name='r2_threshold', description='test-set R^2 the refine loop aims for', unit='1', low=0.0, high=1.0
    ),
    Spec(name='max_refine', description='refine iterations that add samples', unit='1', low=0, high=100),
    Spec(name='refine_samples', description='samples added per refine iteration', unit='1', low=1, high=1000),
    Spec(
        name='rbf_sigma',
        description='Gaussian RBF width on [0, 1]-scaled variables, 0 = leave-one-out',
        unit='1',
        low=0.0,
        high=10.0,
    ),
    Spec(name='algorithm', description='multi-objective GA', choices=('nsga2', 'spea2', 'smsemoa', 'moead')),
    Spec(
        name='engine',
        description='auto (array NSGA-II for nsga2), pymoo or arrays',
        choices=('auto', 'pymoo', 'arrays'),
    ),
    Spec(name='population', description='population size', unit='1', low=4, high=10000),
    Spec(name='generations', description='generations', unit='1', low=1, high=1000000),
    Spec(name='crossover', description='SBX crossover probability', unit='1', low=0.0, high=1.0),
    Spec(name='mutation', description='PM per-variable mutation probability', unit='1', low=0.0, high=1.0),
    Spec(name='seed', description='random seed', unit='1', low=0, high=2**31 - 1),
    Spec(name='weight', description='lambda of the min-max selection (eq 36)', unit='1', low=0.0, high=1.0),
    Spec(name='verify_loads', description='loads of the verification sweep', unit='kg'),
    Spec(
        name='max_pareto',
        description='most Pareto designs in a response (evenly thinned along d1)',
        unit='1',
        low=1,
        high=100000,
    ),
    Spec(
        name='pareto_dirs',
        kind='str_list',
        description="directories a request's pareto_csv may be written in; empty: pareto_csv is refused",
        read_only=True,
    ),
    Spec(
        name='pareto_overwrite',
        kind='bool',
        description="a request's pareto_csv may replace an existing file",
        read_only=True,
    ),
)
_SPEC = {s.name: s for s in SPECS}

_KIND = {f.name: type(getattr(OptimiserConfig(), f.name)) for f in fields(OptimiserConfig)}
REQUEST_FLOATS = tuple(n for n in REQUEST_FIELDS if _KIND[n] is float)
REQUEST_INTS = tuple(n for n in REQUEST_FIELDS if _KIND[n] is int and n != 'seed')  # seed: negative = default
REQUEST_STRINGS = tuple(n for n in REQUEST_FIELDS if _KIND[n] is str)
"""The request fields of :data:`hsehv_opt.config.REQUEST_FIELDS` by their OptimiserConfig type: 0 (or
empty) keeps the node's value; lower/upper, seed and the flags are handled by name."""


def _field(name: str, kind: str, value):
    """``value`` of request field ``name`` checked against the parameter's range; InvalidInputError."""
    try:
        return check(_SPEC[name], kind, value)
    except ParameterError as exc:
        raise InvalidInputError(str(exc).removeprefix('parameter ')) from None


def check_bounds(lower, upper) -> None:
    """k, c, L bounds within the simulator's ranges (InvalidInputError names the bound)."""
    for which, values in (('lower', lower), ('upper', upper)):
        if len(values) != 3:
            raise InvalidInputError(f'{which} needs 3 values (k, c, L), got {len(values)}')
        for name, v, (lo, hi) in zip(('k', 'c', 'L'), values, (K_RANGE, C_RANGE, L_RANGE)):
            if not (math.isfinite(v) and lo <= v <= hi):
                raise InvalidInputError(
                    f'{which} bound of {name} must be finite and in [{lo:g}, {hi:g}], got {v!r}'
                )


def thin(count: int, limit: int) -> np.ndarray:
    """Indices of at most ``limit`` of ``count`` items, evenly spread, both ends kept."""
    if count <= limit:
        return np.arange(count)
    return np.unique(np.round(np.linspace(0, count - 1, limit)).astype(int))


def _design(x, F, f2: float) -> Design:
    return Design(
        k=float(x[0]),
        c=float(x[1]),
        shoe_distance=float(x[2]),
        d1=float(F[0]),
        d2=float(F[1]),
        d3=float(F[2]) if len(F) > 2 else -float(f2),
    )


class RunSlot:
    """One workflow run at a time, with its cancel flag; shared by every request that runs one."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.cancel = threading.Event()
        self.what = ''

    def try_take(self, what: str) -> bool:
        if not self._lock.acquire(blocking=False):
            return False
        self.what = what
        self.cancel.clear()
        return True

    def release(self) -> None:
        self.what = ''
        self._lock.release()

    def busy(self) -> bool:
        return self._lock.locked()

    def wait_free(self, timeout: float) -> bool:
        if self._lock.acquire(timeout=timeout):
            self._lock.release()
            return True
        return False


class Progress:
    """Throttled progress of one run: every phase change, at most one report per PROGRESS_PERIOD."""

    def __init__(self, node: OptimiserNode, generations: int, feedback: Callable | None) -> None:
        self.node = node
        self.generations = generations
        self.feedback = feedback
        self.t0 = time.perf_counter()
        self.phase = ''
        self.last = -math.inf
        self.search = None
        """The search's latest generation report: its evaluations and hypervolume stay after it."""

    def __call__(self, phase: str, prog=None) -> None:
        if prog is not None:
            self.search = prog  # kept even when this report is throttled away
        now = time.monotonic()
        if phase == self.phase and now - self.last < PROGRESS_PERIOD:
            return
        self.phase, self.last = phase, now
        msg = OptimiseProgress()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.phase = phase
        msg.generations = int(self.generations)
        msg.elapsed = time.perf_counter() - self.t0
        if prog is not None:
            msg.generation = int(prog.generation)
        if self.search is not None:
            msg.evaluations = int(self.search.evaluations)
            msg.hypervolume = float(self.search.hypervolume)
        self.node.progress_pub.publish(msg)
        if self.feedback is not None:
            self.feedback(msg)


class OptimiserNode(Node):
    """Thin ROS wrapper of :func:`hsehv_opt.workflow.run`."""

    def __init__(self) -> None:
        super().__init__('optimiser')
        self.params = Parameters(
            self, SPECS, package='hsehv_opt', config_file='optimiser.yaml', on_change=self._check
        )
        self.slot = RunSlot()
        self.closing = False
        self.evaluator = WorkerProcess()  # the true model runs there, so that a cancel kills it at once
        self.evaluator.start()
        self._surrogate = None
        self._run_config: OptimiserConfig | None = None
        self.progress_pub = self.create_publisher(OptimiseProgress, '~/progress', PROGRESS_QOS)
        self._serve(ReentrantCallbackGroup())
        self.get_logger().info(
            'ready: ~/optimise_action, ~/optimise, ~/evaluate, ~/cancel, ~/identify; progress on ~/progress'
        )

    def _serve(self, group: ReentrantCallbackGroup) -> None:
        """Services and actions of the node (all in ``group``)."""
        self.create_service(Optimise, '~/optimise', self._on_optimise, callback_group=group)
        self.create_service(Evaluate, '~/evaluate', self._on_evaluate, callback_group=group)
        self.create_service(Trigger, '~/cancel', self._on_cancel, callback_group=group)
        self.action = ActionServer(
            self,
            OptimiseAction,
            '~/optimise_action',
            self._execute_goal,
            goal_callback=lambda goal: GoalResponse.ACCEPT,
            cancel_callback=self._on_cancel_goal,
            callback_group=group,
            result_timeout=600,
        )
        # ~/identify, and the ride_path of ~/optimise and the action
        self.rides = RideServices(self, group, lambda: self._config_from(self.params.values))

    def close(self) -> None:
        """Stop a running optimisation (bounded): called once by hsehv_ros.entry at shutdown."""
        self.closing = True
        self.slot.cancel.set()
        if not self.slot.wait_free(CLOSE_WAIT):
            self.get_logger().warning(f'the running optimisation did not stop within {CLOSE_WAIT:g} s')
        trace('run stopped')
        self.evaluator.close()
        trace('worker ended')
        self.action.destroy()

    # -- parameters -> config -----------------------------------------------------------------
    @staticmethod
    def _config_from(values: dict) -> OptimiserConfig:
        data = {k: v for k, v in values.items() if k not in NODE_ONLY_KEYS}
        check_bounds(list(data['lower']), list(data['upper']))
        cfg = from_mapping(data).validate()
        check_work(cfg)
        return cfg

    def _check(self, values: dict) -> str | None:
        try:
            self._config_from(values)
        except (OptimiserError, ValueError) as exc:
            return one_line(exc)
        return None

    def request_config(self, req) -> OptimiserConfig:
        """Node parameters overridden by the non-zero / non-empty request fields, each checked
        against the parameter's range (InvalidInputError with the reason)."""
        base = self._config_from(self.params.values)
        ch: dict = {}
        lower, upper = [float(v) for v in req.lower], [float(v) for v in req.upper]
        if any(v != 0.0 for v in lower) or any(v != 0.0 for v in upper):
            if all(v == 0.0 for v in lower) or all(v == 0.0 for v in upper):
                raise InvalidInputError('give both lower and upper bounds (or neither)')
            check_bounds(lower, upper)
            ch['lower'], ch['upper'] = lower, upper
        for name in REQUEST_FLOATS:
            v = float(getattr(req, name))
            if v != 0.0:  # NaN and inf are refused by the range check
                ch[name] = _field(name, 'float', v)
        for name in REQUEST_STRINGS:
            v = getattr(req, name).strip()
            if v:
                ch[name] = v
        for name in REQUEST_INTS:
            v = int(getattr(req, name))
            if v != 0:
                ch[name] = _field(name, 'int', v)
        if req.seed >= 0:
            ch['seed'] = _field('seed', 'int', int(req.seed))
        if req.coupled_frequencies:
            ch['coupled_frequencies'] = True
        if req.use_d3:
            ch['use_d3'] = True
        w = ch.get('weight')
        if w is not None and not 0.0 < w < 1.0:
            raise InvalidInputError(f'weight must be in (0, 1), got {w!r}')
        if req.ride_topic.strip() and not req.ride_path.strip():
            raise InvalidInputError('ride_topic needs ride_path')
        if req.ride_path.strip():
            self.rides.check_path(req.ride_path)  # a regular file or a bag folder (PathRefused)
        cfg = base.replace(**ch).validate()
        check_work(cfg)
        return cfg

    def _pareto_limit(self, req) -> int:
        return (
            _field('max_pareto', 'int', int(req.max_pareto))
            if req.max_pareto
            else int(self.params['max_pareto'])
        )

    def _csv_path(self, req) -> Path | None:
        text = req.pareto_csv.strip()
        if not text:
            return None
        if not self.params['pareto_dirs']:
            msg = f'{text}: pareto_csv is refused: the node allows no folder for it (parameter pareto_dirs)'
            raise PathRefused(msg)
        overwrite = bool(self.params['pareto_overwrite'])
        path = check_writable(text, allowed_dirs=list(self.params['pareto_dirs']), overwrite=overwrite)
        if path.suffix.lower() != '.csv':
            raise PathRefused(f'{text}: pareto_csv must name a .csv file')
        return path

    # -- one run, for the service and the action --------------------------------------------------
    def _optimise(self, req, out, what: str, feedback: Callable | None = None) -> str:
        """Run the workflow for ``req``, fill ``out`` (a response or an action result); returns
        'succeeded', 'aborted' or 'canceled'."""
        if self.closing or not self.slot.try_take(what):
            out.success = False
            out.message = (
                f'refused: an optimisation is already running ({self.slot.what}); wait for it or cancel it'
                if not self.closing
                else 'refused: the node is shutting down'
            )
            return 'aborted'
        try:
            try:
                cfg = self.request_config(req)
                limit = self._pareto_limit(req)
                csv_path = self._csv_path(req)
            except (OptimiserError, ValueError) as exc:
                out.success = False
                out.message = f'invalid request: {one_line(exc)}'
                return 'aborted'
            if control_tuning.wanted(req):
                return self._tune(req, out, cfg, limit, what, feedback)
            progress = Progress(self, cfg.generations, feedback)
            self.get_logger().info(
                f'optimising ({what}): {cfg.algorithm} {cfg.population} x {cfg.generations}, '
                f'objective {cfg.objective}, seed {cfg.seed}'
            )
            ride = None
            try:
                if req.ride_path.strip():  # the car identified from that ride, under its rail
                    ride = self.rides.optimise(
                        cfg, req, cancel=self.slot.cancel.is_set, progress=progress, evaluator=self.evaluator
                    )
                    res, cfg = ride.result, ride.result.config
                else:
                    res = run(
                        cfg, cancel=self.slot.cancel.is_set, progress=progress, evaluator=self.evaluator
                    )
            except CancelledError as exc:
                progress('cancelled')
                if not self.closing:
                    self.evaluator.start()  # a fresh worker for the next request
                out.success = False
                out.message = f'{exc}' if 'cancel' in str(exc) else f'cancelled: {exc}'
                self.get_logger().info(out.message)
                return 'canceled'
            except (OptimiserError, ValueError) as exc:
                progress('failed')
                out.success = False
                out.message = f'failed: {one_line(exc)}'
                return 'aborted'
            except Exception as exc:  # report, keep serving
                progress('failed')
                self.get_logger().error(f'optimisation failed: {exc!r}')
                out.success = False
                out.message = f'failed: {type(exc).__name__}: {exc}'
                return 'aborted'
            self._surrogate = res.surrogate
            self._run_config = cfg
            self._fill(out, res, cfg, limit)
            if ride is not None:
                out.message += RideServices.describe(ride)
            problems = res.problems()
            if problems:
                out.success = False
                out.message = f'untrustworthy result: {"; ".join(problems)} ({out.message})'
            if csv_path is not None and out.success:
                try:
                    self._write_csv(csv_path, res, cfg, overwrite=bool(self.params['pareto_overwrite']))
                    out.message += f'; whole front ({len(res.front_X)} designs) written to {csv_path}'
                except OSError as exc:
                    out.success = False
                    out.message += f'; cannot write {csv_path}: {exc.strerror}'
            (self.get_logger().info if out.success else self.get_logger().warning)(out.message)
            return 'succeeded' if out.success else 'aborted'
        finally:
            self.slot.release()

    def _tune(self, req, out, cfg: OptimiserConfig, limit: int, what: str, feedback) -> str:
        """The tuning of ``req.controller`` (:mod:`hsehv_opt.nodes.control_tuning`), in the run slot."""
        try:
            kw = control_tuning.tuning_request(req, cfg)
        except (OptimiserError, ValueError) as exc:
            out.success = False
            out.message = f'invalid request: {one_line(exc)}'
            return 'aborted'
        progress = Progress(self, kw['generations'], feedback)
        self.get_logger().info(
            f'tuning {kw["controller"]} ({what}): {kw["pop_size"]} x {kw["generations"]}, '
            f'{kw["objective"]} against {kw["effort"]} force, seed {kw["seed"]}'
        )
        t0 = time.perf_counter()
        try:
            res = control_tuning.run_tuning(kw, cancel=self.slot.cancel.is_set, progress=progress)
        except CancelledError as exc:
            progress('cancelled')
            out.success = False
            out.message = f'cancelled: {exc}'
            self.get_logger().info(out.message)
            return 'canceled'
        except (OptimiserError, ValueError) as exc:
            progress('failed')
            out.success = False
            out.message = f'failed: {one_line(exc)}'
            self.get_logger().warning(out.message)
            return 'aborted'
        except Exception as exc:
            progress('failed')
            self.get_logger().error(f'tuning failed: {exc!r}')
            out.success = False
            out.message = f'failed: {type(exc).__name__}: {exc}'
            return 'aborted'
        progress('done')
        idx = np.argsort(res.F[:, 0], kind='stable')[thin(len(res.F), limit)]
        control_tuning.fill(out, res, kw, idx, time.perf_counter() - t0)
        bad = control_tuning.problems(res, kw['ride']['force_limit'])
        if bad:
            out.success = False
            out.message = f'untrustworthy result: {"; ".join(bad)} ({out.message})'
        (self.get_logger().info if out.success else self.get_logger().warning)(out.message)
        return 'succeeded' if out.success else 'aborted'

    def _fill(self, out, res, cfg: OptimiserConfig, limit: int) -> None:
        space = cfg.space()
        order = np.argsort(res.front_F[:, 0], kind='stable')
        idx = order[thin(len(order), limit)]
        _, f2 = natural_frequencies(res.front_X[idx], space, coupled=cfg.coupled_frequencies)
        _, f2c = natural_frequencies(res.chosen_x[None], space, coupled=cfg.coupled_frequencies)
        out.success = True
        out.chosen = _design(res.chosen_x, res.chosen_F, f2c[0])
        out.chosen_d1_verified = float(res.chosen_d1_verified)
        out.chosen_mu = float(res.chosen_mu)
        out.pareto = [_design(res.front_X[i], res.front_F[i], f) for i, f in zip(idx, f2)]
        out.pareto_size = len(res.front_X)
        out.r2_train = float(res.r2_train)
        out.r2_test = float(res.r2_test)
        out.coefficient_names = list(res.surrogate.rsm.scaler.term_names())  # ln(k), ln(c) for a ride
        out.coefficients = [float(v) for v in res.surrogate.rsm.coefficients_si()]
        out.hypervolume = float(res.hypervolume)
        out.reference_point = [float(v) for v in res.reference_point]
        out.evaluations = int(res.moga.evaluations)
        out.true_evaluations = int(res.true_evaluations)
        out.wall_time = float(res.wall_s)
        c = res.chosen_x
        out.message = (
            f'done: k = {c[0]:.6g} N/m, c = {c[1]:.6g} N s/m, L = {c[2]:.6g} m, '
            f'd1 = {res.chosen_F[0]:.4g} (true {res.chosen_d1_verified:.4g}) m/s^2, '
            f'R^2 test {res.r2_test:.4f}, {len(res.front_X)} front points '
            f'({len(idx)} returned), {res.wall_s:.2f} s'
        )

    @staticmethod
    def _write_csv(path: Path, res, cfg: OptimiserConfig, *, overwrite: bool) -> None:
        _, f2 = natural_frequencies(res.front_X, cfg.space(), coupled=cfg.coupled_frequencies)
        order = np.argsort(res.front_F[:, 0], kind='stable')
        with open_new(path, overwrite=overwrite, newline='') as handle:
            writer = csv.writer(handle)
            writer.writerow(['k_n_m', 'c_n_s_m', 'L_m', 'd1_m_s2', 'd2_hz', 'd3_hz'])
            for i in order:
                d = _design(res.front_X[i], res.front_F[i], f2[i])
                writer.writerow([repr(v) for v in (d.k, d.c, d.shoe_distance, d.d1, d.d2, d.d3)])

    # -- service and action callbacks -------------------------------------------------------------
    def _on_optimise(self, req: Optimise.Request, resp: Optimise.Response) -> Optimise.Response:
        self._optimise(req, resp, 'service ~/optimise')
        return resp

    def _execute_goal(self, goal_handle) -> OptimiseAction.Result:
        result = OptimiseAction.Result()

        def feedback(msg: OptimiseProgress) -> None:
            goal_handle.publish_feedback(OptimiseAction.Feedback(progress=msg))

        outcome = self._optimise(goal_handle.request, result, 'action ~/optimise_action', feedback)
        try:
            if outcome == 'succeeded':
                goal_handle.succeed()
            elif outcome == 'canceled' and goal_handle.is_cancel_requested:
                goal_handle.canceled()
            else:
                goal_handle.abort()
        except Exception as exc:  # the context went down with a signal
            if not self.closing:
                raise
            self.get_logger().debug(f'goal not finished at shutdown: {exc}')
        return result

    def _on_cancel_goal(self, goal_handle) -> CancelResponse:
        if self.slot.busy() and self.slot.what.startswith('action'):
            self.slot.cancel.set()
            return CancelResponse.ACCEPT
        return CancelResponse.REJECT

    def _on_cancel(self, req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        if self.slot.busy():
            self.slot.cancel.set()
            resp.success = True
            resp.message = f'cancel requested: the {self.slot.what} run stops within 0.5 s'
        else:
            resp.success = False
            resp.message = 'no optimisation is running'
        return resp

    def _on_evaluate(self, req: Evaluate.Request, resp: Evaluate.Response) -> Evaluate.Response:
        resp.d1_true = resp.d1_surrogate = float('nan')
        try:
            cfg = self._run_config or self._config_from(self.params.values)
            l2 = cfg.lower_shoe_distance
            for name, v, (lo, hi) in (
                ('k', req.k, K_RANGE),
                ('c', req.c, C_RANGE),
                ('shoe_distance', req.shoe_distance, (l2 + CAR_RANGES['l1'][0], l2 + CAR_RANGES['l1'][1])),
                ('load', req.load, CAR_RANGES['load']),
            ):
                if not (math.isfinite(v) and lo <= v <= hi):
                    unit = {'k': 'N/m', 'c': 'N s/m', 'shoe_distance': 'm', 'load': 'kg'}[name]
                    extra = f' (l1 = L - l2 with l2 = {l2:g} m)' if name == 'shoe_distance' else ''
                    raise InvalidInputError(f'{name} must be in [{lo:g}, {hi:g}] {unit}{extra}, got {v!r}')
            out = evaluate_design(
                cfg, [req.k, req.c, req.shoe_distance], float(req.load), surrogate=self._surrogate
            )
        except (OptimiserError, ValueError) as exc:
            resp.success = False
            resp.message = f'invalid design: {one_line(exc)}'
            return resp
        values = [out[k] for k in ('d1_true', 'f1_decoupled', 'f2_decoupled', 'f1_coupled', 'f2_coupled')]
        resp.d1_true = out['d1_true']
        resp.d1_surrogate = out['d1_surrogate']
        resp.f1_decoupled = out['f1_decoupled']
        resp.f2_decoupled = out['f2_decoupled']
        resp.f1_coupled = out['f1_coupled']
        resp.f2_coupled = out['f2_coupled']
        if not all(math.isfinite(v) for v in values) or out['d1_true'] < 0:
            resp.success = False
            resp.message = 'the true model gave no finite, non-negative d1 for this design'
            return resp
        resp.success = True
        resp.message = 'ok' if self._surrogate is not None else 'ok (no surrogate fitted yet)'
        return resp


def main(args=None):
    """Console script ``optimiser``: spin the node on a multi-threaded executor."""
    sys.exit(
        run_node(
            OptimiserNode,
            name='optimiser',
            args=args,
            executor_factory=lambda: MultiThreadedExecutor(num_threads=4),
            startup_errors=(OptimiserError,),
        )
    )


if __name__ == '__main__':
    main()
