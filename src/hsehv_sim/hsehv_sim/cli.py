"""Command line of the simulator: ``python -m hsehv_sim evaluate|reproduce``."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np

from hsehv_core.cliargs import EXIT_BAD_INPUT, OneLineParser, finite
from hsehv_core.paths import probe_write
from hsehv_core.schema import SIM_EVALUATE, tagged

from .car import KLK2, KLK2_RATED_SPEED, CarParameters
from .errors import InvalidParameterError, SimulatorError
from .frequencies import frequency_report
from .peaks import adjacent_peak_to_peak, max_min
from .sine import sine_response
from .steady import steady_peak_to_peak

BYTES_PER_SAMPLE = 400
"""Memory one sample of ``evaluate`` takes at the peak (time, state, load, derivative, excitation,
complex temporaries; tracemalloc peak on 1e5 and 1e6 samples: 280 B, with a margin) [B]."""
MAX_MEMORY_FRACTION = 0.5
"""``evaluate`` refuses a run whose estimate exceeds this fraction of the available memory."""


def available_memory() -> int:
    """Available memory [B] (MemAvailable, or physical memory where /proc/meminfo is absent)."""
    try:
        with open('/proc/meminfo') as fh:
            for line in fh:
                if line.startswith('MemAvailable:'):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES')
    except (ValueError, OSError):
        return 2**31


def check_size(duration: float, dt: float) -> int:
    """Return the number of samples of an evaluate run; raise SimulatorError if it cannot fit in memory."""
    if not (duration > 0 and dt > 0):
        raise InvalidParameterError(f'duration and dt must be > 0, got {duration!r}, {dt!r}')
    samples = duration / dt + 1
    need = samples * BYTES_PER_SAMPLE
    limit = MAX_MEMORY_FRACTION * available_memory()
    if need > limit:
        raise InvalidParameterError(
            f'--duration {duration:g} s at --dt {dt:g} s is {samples:.3g} samples, about '
            f'{need / 2**30:.3g} GiB of memory; at most {limit / 2**30:.3g} GiB is available '
            f'({limit / BYTES_PER_SAMPLE:.3g} samples)'
        )
    return int(round(duration / dt)) + 1


def check_output_file(path: str) -> None:
    """Raise SimulatorError unless a file can be written at path (checked before any work)."""
    p = Path(path)
    if p.is_dir():
        raise InvalidParameterError(f'--output {p}: is a folder, not a file')
    parent = p.parent if str(p.parent) else Path('.')
    try:
        probe_write(parent)
    except OSError as exc:
        raise InvalidParameterError(
            f'--output {p}: cannot write there ({exc.strerror or type(exc).__name__})'
        ) from None


def _add_evaluate(sub) -> None:
    p = sub.add_parser(
        'evaluate',
        help="simulate one design under the paper's sine excitation",
        description='Simulate one design at constant speed under eq 13 excitation (SI units).',
    )
    d = KLK2
    p.add_argument('--m', type=finite, default=d.m, help='empty car mass [kg] (%(default)s)')
    p.add_argument('--J', type=finite, default=d.J, help='moment of inertia [kg m^2] (%(default)s)')
    p.add_argument('--k', type=finite, default=d.k, help='shoe stiffness [N/m] (%(default)s)')
    p.add_argument('--c', type=finite, default=d.c, help='shoe damping [N s/m] (%(default)s)')
    p.add_argument('--l1', type=finite, default=d.l1, help='mass centre to upper shoes [m] (%(default)s)')
    p.add_argument('--l2', type=finite, default=d.l2, help='mass centre to lower shoes [m] (%(default)s)')
    p.add_argument('--load', type=finite, default=0.0, help='passenger load [kg] (%(default)s)')
    p.add_argument('--speed', type=finite, default=KLK2_RATED_SPEED, help='car speed [m/s] (%(default)s)')
    p.add_argument(
        '--amplitude', type=finite, default=1.0e-3, help='left-rail amplitude A1 [m] (%(default)s)'
    )
    p.add_argument(
        '--amplitude-right',
        type=finite,
        default=0.0,
        help='right-rail amplitude A2 [m] (%(default)s; the paper uses 0)',
    )
    p.add_argument('--wavelength', type=finite, default=5.0, help='rail wavelength [m] (%(default)s)')
    p.add_argument('--duration', type=finite, default=10.0, help='simulated time [s] (%(default)s)')
    p.add_argument('--dt', type=finite, default=1.0e-3, help='time step and sample period [s] (%(default)s)')
    p.add_argument(
        '--start',
        choices=('rest', 'steady'),
        default='rest',
        help='rest: zero initial state; steady: periodic steady state (%(default)s)',
    )
    p.add_argument(
        '--point',
        type=finite,
        default=0.0,
        help='height above the mass centre where acceleration is taken [m] (%(default)s)',
    )
    p.add_argument('--json', action='store_true', help='print one JSON object')


def evaluate(args) -> dict:
    """Run the evaluate command and return its result as a dict; SimulatorError if a number of it
    is not finite (inputs that overflow double precision, e.g. ``--k 1e300``)."""
    with np.errstate(all='ignore'):  # an overflow is reported below, as one line
        res = _evaluate(args)
    for group in ('natural_frequencies_hz', None):
        items = res[group].items() if group else res.items()
        for key, value in items:
            values = np.ravel(value) if isinstance(value, (int, float, list, tuple, np.ndarray)) else []
            if len(values) and not np.all(np.isfinite(np.asarray(values, dtype=float))):
                name = f'{group}.{key}' if group else key
                msg = (
                    f'result not finite ({name} = {", ".join(f"{v:g}" for v in values)}): the inputs '
                    'overflow double precision; give physical values'
                )
                raise SimulatorError(msg)
    return res


def _evaluate(args) -> dict:
    car = CarParameters(m=args.m, J=args.J, k=args.k, c=args.c, l1=args.l1, l2=args.l2, load=args.load)
    check_size(args.duration, args.dt)
    resp = sine_response(
        car,
        speed=args.speed,
        amplitude=args.amplitude,
        amplitude_right=args.amplitude_right,
        wavelength=args.wavelength,
        duration=args.duration,
        dt=args.dt,
        start=args.start,
        point=args.point,
    )
    acc = resp.point_acceleration
    steady = float(
        steady_peak_to_peak(
            car.k,
            car.c,
            car.l1,
            car.l2,
            m=car.m,
            J=car.J,
            load=car.load,
            speed=args.speed,
            amplitude=args.amplitude,
            amplitude_right=args.amplitude_right,
            wavelength=args.wavelength,
            point=args.point,
        )
    )
    return {
        'design': car.as_dict() | {'L': car.L},
        'natural_frequencies_hz': frequency_report(car),
        'excitation_frequency_hz': abs(resp.omega) / (2 * np.pi),
        'peak_to_peak_m_s2': max_min(acc),
        'adjacent_peak_to_peak_m_s2': adjacent_peak_to_peak(acc),
        'steady_state_peak_to_peak_m_s2': steady,
        'max_abs_acceleration_m_s2': float(np.max(np.abs(acc))),
        'samples': int(acc.size),
        'modelling': {
            'model': '2-DOF (y, theta), M, C, K of eq 10, force vector of eq 9 (+k y_i)',
            'excitation': 'eq 13 with both rails: y1 = A1 sin(w(t + L/v)), y2 = A1 sin(w t), '
            'y3 = A2 sin(w(t + L/v)), y4 = A2 sin(w t), w = 2 pi v / wavelength',
            'amplitude_left_m': args.amplitude,
            'amplitude_right_m': args.amplitude_right,
            'wavelength_m': args.wavelength,
            'speed_m_s': args.speed,
            'start': args.start,
            'initial_state': 'zero' if args.start == 'rest' else 'periodic steady state',
            'window_s': [0.0, args.duration],
            'dt_s': args.dt,
            'integrator': 'precise integration, T = exp(H dt) by 2^20 doublings of a 4th-order Taylor '
            'increment, exact particular solution of the sinusoidal load',
            'acceleration': "from the equation of motion z' = H z + r at every sample",
            'point_above_mass_centre_m': args.point,
            'peak_to_peak': 'max - min of the sampled acceleration over the window',
        },
    }


def _print_evaluate(res: dict) -> None:
    f = res['natural_frequencies_hz']
    print(
        f'design       k={res["design"]["k"]:g} N/m  c={res["design"]["c"]:g} N s/m  '
        f'l1={res["design"]["l1"]:g} m  l2={res["design"]["l2"]:g} m  load={res["design"]["load"]:g} kg'
    )
    print(
        f'frequencies  decoupled (eq 17) {f["decoupled"][0]:.3f} / {f["decoupled"][1]:.3f} Hz, '
        f'coupled {f["coupled"][0]:.3f} / {f["coupled"][1]:.3f} Hz, '
        f'damped {f["damped"][0]:.3f} / {f["damped"][1]:.3f} Hz'
    )
    print(f'excitation   {res["excitation_frequency_hz"]:.3f} Hz')
    print(
        f'peak-to-peak {res["peak_to_peak_m_s2"]:.4f} m/s^2 (max-min, start {res["modelling"]["start"]}), '
        f'adjacent peaks {res["adjacent_peak_to_peak_m_s2"]:.4f}, steady state '
        f'{res["steady_state_peak_to_peak_m_s2"]:.4f} m/s^2'
    )


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (2 for bad input)."""
    parser = OneLineParser(
        prog='python -m hsehv_sim', description='hsehv simulator: the 2-DOF elevator car model.'
    )
    sub = parser.add_subparsers(dest='command', required=True, parser_class=OneLineParser)
    _add_evaluate(sub)
    rep = sub.add_parser('reproduce', help="the paper's numbers beside ours (Markdown report)")
    rep.add_argument('--output', '-o', help='write the report to this file instead of stdout')
    rep.add_argument('--amplitude', type=finite, default=1.0e-3, help='rail amplitude A1 [m] (%(default)s)')
    args = parser.parse_args(argv)
    try:
        if args.command == 'evaluate':
            res = evaluate(args)
            if args.json:
                print(json.dumps(tagged(SIM_EVALUATE, res), indent=2))
            else:
                _print_evaluate(res)
        else:
            from .reproduce import report

            if args.output:
                check_output_file(args.output)
            text = report(amplitude=args.amplitude)
            if args.output:
                with open(args.output, 'w') as fh:
                    fh.write(text)
                print(f'wrote {args.output}')
            else:
                print(text)
    except (SimulatorError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(f'error: {exc.strerror or exc}: {getattr(exc, "filename", "") or ""}', file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0
