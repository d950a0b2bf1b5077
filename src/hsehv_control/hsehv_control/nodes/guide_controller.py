"""guide_controller node: the active guide's controller, in lockstep with the simulator.

Subscribes ``guide/sensors`` (hsehv_msgs/GuideSensors) and, for every message, publishes exactly one
``guide/force`` (hsehv_msgs/GuideForce) with the same ``sequence`` and header: the commands of
:mod:`hsehv_control.controllers` (``controller``: none, skyhook, lqr, map, lqr_map) designed from the
car of the parameters (``m``, ``J``, ``k``, ``c``, ``l1``, ``l2``, ``load``: the nominal or identified
car, named as the simulator's, never the plant's true one). Both topics are reliable, keep-last 100,
volatile (:data:`hsehv_ros.lockstep.LOCKSTEP_QOS`). A ``sequence`` of 0 starts a new run (the
controller is reset; parameters changed meanwhile apply from then; a ``dt`` other than the one
designed for redesigns it).

The lockstep loop runs on a thread of its own that waits on the subscription and takes each message
directly (:class:`hsehv_ros.lockstep.DirectSubscription`); the executor serves only the parameter
services. Per sample nothing is logged: counts are warned about, throttled, and summed up at the stop.

Parameters are checked at start-up (the controller is designed then; a force_limit <= 0, a NaN or
negative option, an unknown controller, a car it cannot design for: one line, exit code 2) and on
every change. A controller that fails at a sample answers that sample with NaN forces, which the
simulator counts as unanswered and replaces by zero force.
"""

from __future__ import annotations

import math
import sys
import threading
from typing import Any

import numpy as np
from hsehv_msgs.msg import GuideForce, GuideSensors
from rclpy.node import Node

from hsehv_core.text import one_line
from hsehv_ros.entry import run
from hsehv_ros.lockstep import FORCE_TOPIC, LOCKSTEP_QOS, SENSORS_TOPIC, DirectSubscription
from hsehv_ros.parameters import Parameters, Spec
from hsehv_ros.paths import check_readable
from hsehv_ros.publishing import publish_waiting
from hsehv_sim.active.actuator import FORCE_LIMIT_RANGE
from hsehv_sim.active.sensors import SensorReading
from hsehv_sim.car import CarParameters, car_range
from hsehv_sim.errors import SimulatorError

from ..controllers import CONTROLLERS, Controller, make_controller
from ..errors import ControllerError
from ..railmap import RailMap

NAME = 'guide_controller'
WAIT = 0.1
"""Longest wait of the lockstep thread before it looks at its stop flag [s]."""
WARN_PERIOD = 5.0
"""Least time between two warnings of one kind [s]."""

OPTIONS = (
    ('gain', 'skyhook damping per shoe; -1: 0.7 sqrt(k m)', 'N s/m'),
    ('highpass_hz', 'skyhook: corner of the leaky velocity integration', 'Hz'),
    ('accel_weight', "lqr: weight on (y'' / 1 mg)^2", '1'),
    ('rot_weight', "lqr: weight on (1 m theta'' / 1 mg)^2", '1'),
    ('gap_weight', 'lqr: weight on (gap / 1 mm)^2 per shoe', '1'),
    ('force_weight', 'lqr: weight on (command / 100 N)^2 per shoe', '1'),
    ('speed', 'lqr: car speed of the rail model', 'm/s'),
    ('rail_noise', "lqr: scale of the rail model's FRA class 6 rate intensity", '1'),
    ('model_noise', "lqr: process noise on the car's accelerations", 'm/s^2 rms per sqrt(s)'),
    ('leak_hz', 'lqr: leak of the rail states', 'Hz'),
    ('disturbance_noise', 'lqr: drive of the unknown-force states (model error)', 'm/s^3 rms per sqrt(s)'),
    ('delay_s', 'lqr, map, lqr_map: actuator transport delay assumed', 's'),
    ('bandwidth_hz', 'lqr, map, lqr_map: actuator bandwidth assumed', 'Hz'),
    ('ay_noise', 'lqr: accelerometer noise assumed', 'm/s^2 rms'),
    ('atheta_noise', 'lqr: angular-acceleration noise assumed', 'rad/s^2 rms'),
    ('gap_noise', 'lqr: gap-sensor noise assumed', 'm rms'),
    ('preview_s', 'map, lqr_map: look-ahead; -1: actuator delay + lag time constant', 's'),
    ('map_gain', 'map, lqr_map: fraction of the mapped rail force cancelled', '1'),
)
"""(name, description, unit) of the controller options, parameters ``options.<name>``."""


def _car_spec(name: str, description: str, unit: str) -> Spec:
    return Spec(name=name, description=description, unit=unit, **car_range(name))


SPECS = (
    Spec(name='controller', description='controller', choices=CONTROLLERS),
    Spec(
        name='force_limit',
        description='largest command per actuator',
        unit='N',
        low=FORCE_LIMIT_RANGE[0],
        high=FORCE_LIMIT_RANGE[1],
    ),
    Spec(
        name='dt',
        description='sample period designed for (redesigned for the dt the sensors carry)',
        unit='s',
        low=1.0e-5,
        high=1.0,
    ),
    _car_spec('m', 'empty car mass', 'kg'),
    _car_spec('J', 'moment of inertia about the mass centre', 'kg m^2'),
    _car_spec('k', 'guide-shoe stiffness', 'N/m'),
    _car_spec('c', 'guide-shoe damping', 'N s/m'),
    _car_spec('l1', 'mass centre to upper shoes', 'm'),
    _car_spec('l2', 'mass centre to lower shoes', 'm'),
    _car_spec('load', 'passenger load added to the mass', 'kg'),
    Spec(name='rail_map', description='rail map file (CSV or JSON) for map and lqr_map; empty: none'),
    Spec(
        name='map_dirs',
        kind='str_list',
        description='directories a rail_map may lie in; empty: any readable regular file',
    ),
) + tuple(
    Spec(name=f'options.{name}', description=text, unit=unit, kind='float') for name, text, unit in OPTIONS
)


def car_of(values: dict[str, Any]) -> CarParameters:
    """The car the controller is designed for."""
    try:
        return CarParameters(**{key: float(values[key]) for key in ('m', 'J', 'k', 'c', 'l1', 'l2', 'load')})
    except (SimulatorError, ValueError) as exc:
        raise ControllerError(f'the car: {exc}') from None


def load_map(values: dict[str, Any]) -> RailMap | None:
    """The rail map the parameters name (path checked first), or None."""
    if not values['rail_map']:
        return None
    path = check_readable(values['rail_map'], allowed_dirs=list(values['map_dirs']))
    return RailMap.load(path)


def build(values: dict[str, Any], *, dt: float, rail_map: RailMap | None) -> Controller:
    """The controller of the parameters at sample period ``dt`` [s]; ControllerError (one line) if not."""
    if not values['force_limit'] > 0.0:
        raise ControllerError(f'force_limit must be > 0 N, got {values["force_limit"]:g}')
    name = values['controller']
    car = car_of(values)
    probe = make_controller(name, car=car, dt=dt, force_limit=values['force_limit'], rail_map=rail_map)
    defaults = type(probe).defaults
    # an option equal to the library default is left to the controller (-1 there means automatic);
    # tests/hsehv_control check that every library option has its parameter
    options = {
        key: values[f'options.{key}']
        for key in defaults
        if f'options.{key}' in values and values[f'options.{key}'] != defaults[key]
    }
    if not options:
        return probe
    return make_controller(
        name, car=car, dt=dt, force_limit=values['force_limit'], options=options, rail_map=rail_map
    )


class GuideControllerNode(Node):
    """Answers every GuideSensors with one GuideForce, on a lockstep thread of its own."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NAME, **kwargs)
        self.params = Parameters(
            self, SPECS, package='hsehv_control', config_file='guide_controller.yaml', on_change=self._check
        )
        values = dict(self.params.values)
        self.rail_map = load_map(values)
        self.dt = float(values['dt'])
        self.controller = build(values, dt=self.dt, rail_map=self.rail_map)
        self.pending: dict[str, Any] | None = None  # parameters changed: apply at the next run
        self.stats = {'answered': 0, 'runs': 0, 'failed': 0, 'out_of_sequence': 0}
        self.last_sequence = -1
        self.publisher = self.create_publisher(GuideForce, FORCE_TOPIC, LOCKSTEP_QOS)
        self.sensors = DirectSubscription(self, GuideSensors, SENSORS_TOPIC, LOCKSTEP_QOS)
        self.out = GuideForce()  # one message, refilled per sample
        self.nan = np.full(4, math.nan)
        self.stopping = False
        opts = ', '.join(f'{k}={v:g}' for k, v in self.controller.options.items()) or 'no options'
        self.get_logger().info(
            f'{self.controller.name} designed for {car_of(values).as_dict()} at dt={self.dt:g} s, '
            f'force limit {values["force_limit"]:g} N ({opts}); answering {self.sensors.topic_name} '
            f'on {self.publisher.topic_name}'
        )
        self.thread = threading.Thread(target=self._loop, name='guide-lockstep', daemon=True)
        self.thread.start()

    def _check(self, values: dict[str, Any]) -> str | None:
        try:
            build(
                values, dt=self.dt if hasattr(self, 'dt') else float(values['dt']), rail_map=load_map(values)
            )
        except (ControllerError, ValueError) as exc:  # PathRefused is a ValueError
            return one_line(exc)
        if hasattr(self, 'controller'):
            self.pending = dict(values)
        return None

    # -- lockstep thread ---------------------------------------------------------------------------
    def _loop(self) -> None:
        take = self.sensors.take
        try:
            while not self.stopping:
                msg = take()
                if msg is None:
                    self.sensors.wait(WAIT)
                    continue
                self._answer(msg)
        except Exception as exc:  # a take after the context went down at the stop
            if not self.stopping:
                print(
                    f'{NAME}: lockstep loop stopped: {type(exc).__name__}: {exc}', file=sys.stderr, flush=True
                )

    def _new_run(self, dt: float) -> None:
        values = self.pending
        if values is not None or abs(dt - self.dt) > 1e-12 * self.dt:
            values = values if values is not None else dict(self.params.values)
            self.pending = None
            try:
                rail_map = (
                    load_map(values)
                    if values['rail_map'] != self.params.values['rail_map']
                    else self.rail_map
                )
                self.controller = build(values, dt=dt, rail_map=rail_map)
                self.rail_map = rail_map
                self.dt = dt
                self.get_logger().info(
                    f'{self.controller.name} designed for dt={dt:g} s from the next sample'
                )
            except (ControllerError, ValueError) as exc:
                self.get_logger().error(
                    f'cannot design {values["controller"]} for dt={dt:g} s: {one_line(exc)}; '
                    'answering NaN (the simulator holds zero force)'
                )
                self.controller = None
        if self.controller is not None:
            self.controller.reset()
        self.stats['runs'] += 1

    def _answer(self, msg: GuideSensors) -> None:
        seq = msg.sequence
        if seq == 0:
            self._new_run(float(msg.dt))
        elif seq != self.last_sequence + 1:
            self.stats['out_of_sequence'] += 1
            self.get_logger().warning(
                f'sample {seq} after {self.last_sequence}: not the next one '
                f'({self.stats["out_of_sequence"]} so far); answered all the same',
                throttle_duration_sec=WARN_PERIOD,
            )
        self.last_sequence = seq
        force = self.nan
        ctrl = self.controller
        if ctrl is not None:
            try:
                force = ctrl.step(
                    SensorReading(
                        dt=msg.dt,
                        car_height=msg.car_height,
                        car_speed=msg.car_speed,
                        ay=msg.ay,
                        atheta=msg.atheta,
                        gap=msg.gap,
                    )
                )
            except Exception as exc:  # one bad sample must not end the loop
                self.stats['failed'] += 1
                force = self.nan
                self.get_logger().warning(
                    f'{ctrl.name} failed at sample {seq}: {type(exc).__name__}: {exc} '
                    f'({self.stats["failed"]} so far); answered NaN',
                    throttle_duration_sec=WARN_PERIOD,
                )
        out = self.out
        out.header = msg.header
        out.sequence = seq
        out.force = force
        publish_waiting(self.publisher, out, node=self)
        self.stats['answered'] += 1

    def close(self) -> None:
        """Stop the lockstep thread (bounded) and sum up (called once by hsehv_ros.entry.run)."""
        self.stopping = True
        self.sensors.wake()
        self.thread.join(2.0)
        s = self.stats
        print(
            f'{NAME}: stopped; {s["answered"]} samples answered in {s["runs"]} runs, {s["failed"]} failed, '
            f'{s["out_of_sequence"]} out of sequence',
            file=sys.stderr,
            flush=True,
        )


def _build() -> GuideControllerNode:
    """The node; a stop signal during its construction (the design takes a while, and the signal shuts
    the context down under it) is a clean stop, as in the analyser."""
    import rclpy

    try:
        return GuideControllerNode()
    except Exception:
        if not rclpy.ok():
            raise KeyboardInterrupt from None
        raise


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run hsehv_control guide_controller``."""
    sys.exit(run(_build, name=NAME, args=args, startup_errors=(ControllerError, SimulatorError)))


if __name__ == '__main__':
    main()
