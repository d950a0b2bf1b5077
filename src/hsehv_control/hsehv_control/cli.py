"""Command line: ``python -m hsehv_control evaluate|tune``.

``evaluate`` rides the car at constant speed over the travel, passive and with a controller, and
prints the ISO figures (Wd A95 and max pk-pk of the side-to-side acceleration) and the actuator
forces; ``--trace FILE.csv`` writes the active ride sample by sample. ``tune`` searches the
controller's options for the front of A95 against actuator force (:mod:`hsehv_control.tune`).
Bad input: one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import replace
from pathlib import Path

from hsehv_core.cliargs import (
    EXIT_BAD_INPUT,
    OneLineParser,
    finite,
    key_range,
    key_value,
    non_negative,
    positive,
)
from hsehv_core.jsonable import jsonable
from hsehv_core.schema import CONTROL_EVALUATE, CONTROL_TUNE, tagged
from hsehv_core.units import MG
from hsehv_sim.active.actuator import DEFAULT_BANDWIDTH_HZ, DEFAULT_DELAY_S, DEFAULT_FORCE_LIMIT
from hsehv_sim.active.sensors import DEFAULT_ATHETA_NOISE, DEFAULT_AY_NOISE, DEFAULT_GAP_NOISE
from hsehv_sim.car import KLK2, KLK2_RATED_SPEED, CarParameters
from hsehv_sim.errors import SimulatorError

from .controllers import CONTROLLERS
from .errors import ControllerError
from .evaluate import DEFAULT_SETTLE_S, RAILS, evaluate, make_rail, write_trace
from .railmap import RailMap
from .tune import DEFAULT_VARIABLES, tune_controller


def add_ride_arguments(p: argparse.ArgumentParser) -> None:
    """The car, plant, ride, actuator and sensor arguments of evaluate and tune."""
    car = p.add_argument_group('the car the controller is designed for (default: KLK2, Table 1)')
    for name, unit in (('m', 'kg'), ('J', 'kg m^2'), ('k', 'N/m'), ('c', 'N s/m'), ('l1', 'm'), ('l2', 'm')):
        car.add_argument(
            f'--{name}', type=finite, default=getattr(KLK2, name), help=f'[{unit}] (default %(default)g)'
        )
    plant = p.add_argument_group('the plant ridden (default: the same car): a mismatch')
    for name, unit in (('m', 'kg'), ('J', 'kg m^2'), ('k', 'N/m'), ('c', 'N s/m')):
        plant.add_argument(
            f'--plant-{name}',
            type=finite,
            default=None,
            metavar=name.upper(),
            help=f'[{unit}] (default: --{name})',
        )
    ride = p.add_argument_group('the ride')
    ride.add_argument('--speed', type=finite, default=KLK2_RATED_SPEED, help='[m/s] (default %(default)g)')
    ride.add_argument('--travel', type=positive, default=150.0, help='[m] (default %(default)g)')
    ride.add_argument(
        '--rail',
        choices=RAILS,
        default='guide_rail',
        help="guide_rail: the ride case's realistic rail (default)",
    )
    ride.add_argument('--rail-seed', type=int, default=0, metavar='N', help='seed of the rail (default 0)')
    ride.add_argument('--dt', type=positive, default=1.0e-3, help='loop period [s] (default %(default)g)')
    ride.add_argument(
        '--settle',
        type=non_negative,
        default=DEFAULT_SETTLE_S,
        help='figures start this long after the start [s] (default %(default)g)',
    )
    act = p.add_argument_group('actuator and sensors')
    act.add_argument(
        '--force-limit',
        type=finite,
        default=DEFAULT_FORCE_LIMIT,
        metavar='N',
        help='[N] (default %(default)g)',
    )
    act.add_argument(
        '--actuator-delay',
        type=non_negative,
        default=DEFAULT_DELAY_S,
        metavar='S',
        help='[s] (default %(default)g)',
    )
    act.add_argument(
        '--actuator-bandwidth',
        type=positive,
        default=DEFAULT_BANDWIDTH_HZ,
        metavar='HZ',
        help='[Hz] (default %(default)g)',
    )
    act.add_argument(
        '--ay-noise',
        type=non_negative,
        default=DEFAULT_AY_NOISE,
        help='accelerometer noise [m/s^2 rms, not mg] (default %(default).3g: 0.3 mg)',
    )
    act.add_argument(
        '--atheta-noise',
        type=non_negative,
        default=DEFAULT_ATHETA_NOISE,
        help='[rad/s^2 rms] (default %(default)g)',
    )
    act.add_argument(
        '--gap-noise', type=non_negative, default=DEFAULT_GAP_NOISE, help='[m rms] (default %(default)g)'
    )
    act.add_argument('--sensor-seed', type=int, default=0, metavar='N')


def cars_from(args) -> tuple[CarParameters, CarParameters]:
    """(design car, plant) of the arguments; SimulatorError if not physical."""
    car = CarParameters(m=args.m, J=args.J, k=args.k, c=args.c, l1=args.l1, l2=args.l2)
    changes = {
        n: getattr(args, f'plant_{n}')
        for n in ('m', 'J', 'k', 'c')
        if getattr(args, f'plant_{n}') is not None
    }
    return car, replace(car, **changes)


def ride_kwargs(args) -> dict:
    """evaluate()'s keyword arguments of the ride, actuator and sensors (not the controller)."""
    car, plant = cars_from(args)
    if args.force_limit <= 0:
        msg = f'--force-limit must be > 0, got {args.force_limit:g}'
        raise ControllerError(msg)
    return {
        'car': car,
        'plant': plant,
        'rail': make_rail(args.rail, seed=args.rail_seed, travel=args.travel),
        'speed': args.speed,
        'travel': args.travel,
        'force_limit': args.force_limit,
        'delay_s': args.actuator_delay,
        'bandwidth_hz': args.actuator_bandwidth,
        'dt': args.dt,
        'ay_noise': args.ay_noise,
        'atheta_noise': args.atheta_noise,
        'gap_noise': args.gap_noise,
        'sensor_seed': args.sensor_seed,
        'settle_s': args.settle,
    }


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog='python -m hsehv_control',
        description='Active guides: ride a car passive and with a controller (evaluate), or tune a '
        "controller's options (tune).",
    )
    sub = p.add_subparsers(dest='command', required=True, parser_class=OneLineParser)
    ev = sub.add_parser('evaluate', help='one ride, passive and with a controller')
    add_ride_arguments(ev)
    ev.add_argument(
        '--controller', choices=CONTROLLERS, default='lqr', help='(default %(default)s; lqr is an LQG)'
    )
    ev.add_argument(
        '--option',
        type=key_value,
        action='append',
        default=[],
        metavar='KEY=VALUE',
        help='a controller option (repeatable), e.g. gain=5000 for skyhook',
    )
    ev.add_argument(
        '--rail-map',
        metavar='FILE',
        help='rail map (CSV or JSON) for map and lqr_map '
        '(default: built from an earlier passive ride of the plant, measured by its sensors)',
    )
    ev.add_argument('--save-map', metavar='FILE', help='write the rail map used (CSV, or JSON by suffix)')
    ev.add_argument('--trace', metavar='FILE.csv', help='write the active ride, one row per sample')
    ev.add_argument('--json', action='store_true', help='print one JSON object')
    add_tune_parser(sub)
    return p


def evaluation_dict(ev, kw: dict) -> dict:
    """The JSON object of an evaluation."""
    return {
        'controller': ev.controller,
        'options': ev.options,
        'car': kw['car'].as_dict(),
        'plant': kw['plant'].as_dict(),
        'speed_m_s': kw['speed'],
        'travel_m': kw['travel'],
        'dt_s': kw['dt'],
        'settle_s': kw['settle_s'],
        'actuator': {
            'force_limit_n': kw['force_limit'],
            'delay_s': kw['delay_s'],
            'bandwidth_hz': kw['bandwidth_hz'],
        },
        'sensors': {
            'ay_noise_m_s2': kw['ay_noise'],
            'atheta_noise_rad_s2': kw['atheta_noise'],
            'gap_noise_m': kw['gap_noise'],
            'seed': kw['sensor_seed'],
        },
        'passive': ev.passive.as_dict(),
        'active': ev.active.as_dict(),
        'a95_reduction': ev.a95_reduction,
        'pkpk_reduction': ev.pkpk_reduction,
        'missing_commands': ev.active_ride.missing,
        'notes': ev.notes,
    }


def _check_writable(option: str, path: str | None) -> None:
    """ControllerError unless a file can be written at ``path`` (checked before any ride)."""
    if not path:
        return
    p = Path(path)
    parent = p.parent if str(p.parent) else Path('.')
    if p.is_dir() or not parent.is_dir() or not os.access(parent, os.W_OK):
        msg = f'{option} {p}: cannot write a file there'
        raise ControllerError(msg)


def _evaluate(args) -> int:
    _check_writable('--trace', args.trace)
    _check_writable('--save-map', args.save_map)
    kw = ride_kwargs(args)
    rail_map = RailMap.load(args.rail_map) if args.rail_map else None
    ev = evaluate(controller=args.controller, options=dict(args.option), rail_map=rail_map, **kw)
    if args.save_map and ev.rail_map is not None:
        ev.rail_map.save(args.save_map)
    if args.trace:
        write_trace(args.trace, ev.active_ride)
    out = evaluation_dict(ev, kw)
    if args.json:
        print(json.dumps(jsonable(tagged(CONTROL_EVALUATE, out)), indent=2))
        return 0
    pa, ac = ev.passive, ev.active
    plant, car = kw['plant'], kw['car']
    design = 'the same car' if car == plant else f'the car {_car_text(car)}'
    print(f'{args.controller} on the car {_car_text(plant)}; designed for {design}')
    print(
        f'  {args.rail} rail seed {args.rail_seed}, {kw["speed"]:g} m/s over {kw["travel"]:g} m, '
        f'actuator {kw["delay_s"]:g} s / {kw["bandwidth_hz"]:g} Hz / {kw["force_limit"]:g} N'
    )
    print(
        f'  Wd A95      passive {pa.a95 / MG:8.3f} mg  active {ac.a95 / MG:8.3f} mg  '
        f'reduction {ev.a95_reduction:6.1%}'
    )
    print(
        f'  max pk-pk   passive {pa.max_pkpk / MG:8.3f} mg  active {ac.max_pkpk / MG:8.3f} mg  '
        f'reduction {ev.pkpk_reduction:6.1%}'
    )
    print('  force peak  ' + ' '.join(f'{v:7.1f}' for v in ac.force_peak) + ' N (shoes 1-4)')
    print('  force rms   ' + ' '.join(f'{v:7.1f}' for v in ac.force_rms) + ' N')
    for note in ev.notes:
        print(f'  note: {note}')
    return 0


def _car_text(car) -> str:
    """``m 1535 kg, J 8090 kg m^2, k 100000 N/m, c 1000 N s/m, l1 2.8 m, l2 3.7 m`` (+ load if any)."""
    text = (
        f'm {car.m:g} kg, J {car.J:g} kg m^2, k {car.k:g} N/m, c {car.c:g} N s/m, l1 {car.l1:g} m, '
        f'l2 {car.l2:g} m'
    )
    return text + (f', load {car.load:g} kg' if car.load else '')


def add_tune_parser(sub) -> None:
    """The ``tune`` subcommand."""
    tp = sub.add_parser('tune', help='NSGA-II over the controller options: ride quality against force')
    add_ride_arguments(tp)
    tp.set_defaults(travel=40.0)
    tp.add_argument(
        '--controller',
        choices=tuple(DEFAULT_VARIABLES),
        default='lqr',
        help='(default %(default)s; lqr is an LQG)',
    )
    tp.add_argument(
        '--var',
        type=key_range,
        action='append',
        default=[],
        metavar='NAME=LOW:HIGH',
        help="a variable and its bounds (repeatable; default: the controller's own)",
    )
    tp.add_argument(
        '--option',
        type=key_value,
        action='append',
        default=[],
        metavar='KEY=VALUE',
        help='a fixed controller option (repeatable)',
    )
    tp.add_argument('--tune-shoes', action='store_true', help="also tune the shoes' k and c")
    tp.add_argument('--objective', choices=('a95', 'max_pkpk'), default='a95')
    tp.add_argument('--effort', choices=('peak', 'rms'), default='peak')
    tp.add_argument('--pop-size', type=int, default=8, help='NSGA-II population (default %(default)s)')
    tp.add_argument('--generations', type=int, default=4, help='NSGA-II generations (default %(default)s)')
    tp.add_argument('--seed', type=int, default=0, help='seed of the search (default %(default)s)')
    tp.add_argument('--json', action='store_true', help='print one JSON object')


def run_tune(args) -> int:
    """The ``tune`` subcommand."""
    ride = ride_kwargs(args)
    res = tune_controller(
        controller=args.controller,
        ride=ride,
        variables=dict(args.var) or None,
        options=dict(args.option),
        tune_shoes=args.tune_shoes,
        objective=args.objective,
        effort=args.effort,
        pop_size=args.pop_size,
        generations=args.generations,
        seed=args.seed,
    )
    if args.json:
        print(json.dumps(jsonable(tagged(CONTROL_TUNE, res.as_dict())), indent=2))
        return 0
    print(
        f'{args.controller}: front of {len(res.F)} designs from {res.evaluations} rides '
        f'(passive {args.objective} {res.passive / MG:.3f} mg)'
    )
    for i, (x, f) in enumerate(zip(res.X, res.F)):
        mark = '*' if i == res.chosen else ' '
        vals = ' '.join(f'{n}={v:.4g}' for n, v in zip(res.variables, x))
        print(f' {mark} {args.objective} {f[0] / MG:8.3f} mg  {args.effort} force {f[1]:7.1f} N  {vals}')
    for note in res.notes:
        print(f'note: {note}')
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == 'evaluate':
            return _evaluate(args)
        return run_tune(args)
    except (ControllerError, SimulatorError, ValueError) as exc:
        print(f'python -m hsehv_control {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(
            f'python -m hsehv_control {args.command}: error: {exc.strerror or exc}: {exc.filename}',
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
