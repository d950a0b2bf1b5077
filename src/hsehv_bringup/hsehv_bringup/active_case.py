"""The third case of the study: the measured car of the ride case with active guides, in the ROS graph.

The ride case's car on its realistic rail (written as a rail survey for rail_profile), over a section
at constant speed, ridden through rail_profile -> simulator (``active: true``) <-> guide_controller in
lockstep, once per controller: passive (``none``: the controller answers zero, so the sensors are
read and recorded all the same), skyhook, LQR (LQG) and LQR + rail map. The controllers are designed
for the car the ride case identified (k and c from ``~/identify``), not the simulated one; the rail
map comes from the passive ride's recorded sensors (``RailMap.from_ride``), never from the rail.
Each ride is recorded (car/state, guide/sensors, guide/force) and its figures (Wd A95, max pk-pk,
peak and rms force) come from the bag.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np

from hsehv_analysis.iso.weighting import apply_exact
from hsehv_control.evaluate import ride_figures
from hsehv_control.railmap import RailMap
from hsehv_core.units import MG
from hsehv_sim.car import CarParameters

from . import ride_case
from .settings import StudyError

CONTROLLERS = ('none', 'skyhook', 'lqr', 'lqr_map')
NAMES = {'none': 'passive', 'skyhook': 'skyhook', 'lqr': 'LQR (LQG)', 'lqr_map': 'LQR + rail map'}


def _say(msg: str) -> None:
    print(f'[study] active case: {msg}', flush=True)


def _survey(rail, low: float, high: float, path: Path, step: float = 0.002) -> Path:
    """The rail between ``low`` and ``high`` (rail heights [m]) as a survey CSV height,left,right."""
    h = np.arange(low, high + step, step)
    left, right = rail.evaluate(h)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(
        path, np.column_stack([h, left, right]), delimiter=',', header='height,left,right', comments=''
    )
    return path


def _read_bag(bag: Path) -> dict:
    from rosbags.highlevel import AnyReader

    states, sensors, forces = [], [], []
    with AnyReader([bag]) as reader:
        for c, _, raw in reader.messages():
            msg = reader.deserialize(raw, c.msgtype)
            {'/car/state': states, '/guide/sensors': sensors, '/guide/force': forces}[c.topic].append(msg)
    blocks = [s for s in states if len(s.trip_time)]
    return {
        't': np.concatenate([np.asarray(b.trip_time) for b in blocks]),
        'ay': np.concatenate([np.asarray(b.y_ddot) for b in blocks]),
        'force': np.concatenate([np.asarray(b.force).reshape(-1, 4) for b in blocks]),
        'missing': int(sum(b.force_missing for b in blocks)),
        'height': np.array([m.car_height for m in sensors]),
        'm_ay': np.array([m.ay for m in sensors]),
        'm_atheta': np.array([m.atheta for m in sensors]),
        'm_gap': np.array([np.asarray(m.gap) for m in sensors]),
        'commands': np.array([np.asarray(m.force) for m in forces]),
        'dt': float(blocks[0].dt),
    }


def _ride(
    client,
    graph,
    out: Path,
    name: str,
    controller: str,
    *,
    car,
    design: dict,
    survey: Path,
    acfg: dict,
    rail_map: Path | None,
) -> dict:
    bag = out / 'bags' / f'active_{name}'
    if bag.exists():
        shutil.rmtree(bag)
    sim = graph.start(
        'hsehv_sim',
        'simulator',
        m=car.m,
        J=car.J,
        k=car.k,
        c=car.c,
        l1=car.l1,
        l2=car.l2,
        active=True,
        answer_timeout=2.0,
    )
    guide = dict(design, controller=controller)
    if rail_map is not None:
        guide['rail_map'] = str(rail_map)
    ctl = graph.start('hsehv_control', 'guide_controller', **guide)
    rec = graph.start(
        'hsehv_analysis',
        'recorder',
        topics=['car/state', 'guide/sensors', 'guide/force'],
        output=str(bag),
        storage='mcap',
    )
    node = client.node
    client.wait_for(
        lambda: (
            node.count_subscribers('/car/state') >= 3
            and node.count_subscribers('/guide/sensors') >= 2
            and node.count_subscribers('/guide/force') >= 2
        ),
        120.0,
        f'the recorder and the guide controller of the {name} ride to subscribe',
    )
    time.sleep(2.0)  # let both ends of every new pair match before the first sample (as run_trip does)
    client.states.clear()
    speed, length = float(acfg['speed']), float(acfg['length'])
    rail = graph.start(
        'hsehv_sim',
        'rail_profile',
        profile__type='survey',
        profile__survey_path=str(survey),
        motion__type='constant',
        motion__speed=speed,
        motion__duration=length / speed,
        motion__start_height=float(acfg['start_height']),
        shoe_l1=car.l1,
        shoe_l2=car.l2,
        time_scale=1000.0,
        wait_for=['shoe_excitation=1', 'car/state=3', 'guide/sensors=2', 'guide/force=2'],
        wait_timeout=120.0,
    )
    t0 = time.monotonic()
    client.wait_for(lambda: any(s.trip_end for s in client.states), 900.0, f'the {name} ride to end')
    wall = time.monotonic() - t0
    for node in (rail, rec, ctl, sim):
        graph.stop(node)
    data = _read_bag(bag)
    n = data['t'].size
    if data['missing'] or data['height'].size != n:
        raise StudyError(
            f'{name}: {data["missing"]} of {n} samples unanswered, {data["height"].size} sensor readings '
            f'recorded for {n} states ({sum(len(s.trip_time) for s in client.states)} states seen live)'
        )
    data['bag'] = bag
    data['wall_s'] = wall
    _say(
        f'{NAMES[controller]}: {n} samples in lockstep, {n / max(wall, 1e-9):.0f} round trips/s, '
        'every one answered'
    )
    return data


def run(client, graph, out: Path, settings: dict, identified: dict | None) -> dict:
    """The active case on the study's graph (the study's simulator and rail_profile are stopped
    first: one car on car/state). Returns its summary."""
    t_start = time.monotonic()
    cfg, acfg = settings['ride'], settings['active']
    car = CarParameters(**{k: float(v) for k, v in cfg['car'].items()})
    design = {k: float(getattr(car, k)) for k in ('m', 'J', 'k', 'c', 'l1', 'l2')}
    source = 'car file'
    if identified:  # the controllers are designed for the identified car, not the simulated one
        design['k'], design['c'] = float(identified['k_n_m']), float(identified['c_n_s_m'])
        source = 'identified'
    for node in graph.nodes:
        if node.name in ('simulator', 'rail_profile') and node.running():
            graph.stop(node)
    rail = ride_case._rail(cfg)
    start, length = float(acfg['start_height']), float(acfg['length'])
    survey = _survey(
        rail, start - car.l2 - 1.0, start + car.l1 + length + 1.0, out / 'active' / 'rail_survey.csv'
    )
    _say(
        f'{length:g} m at {acfg["speed"]:g} m/s from {start:g} m over the ride case rail, controllers '
        f'designed for k={design["k"]:.0f} N/m, c={design["c"]:.0f} N s/m ({SOURCES[source]})'
    )
    rides, rail_map = {}, None
    for controller in acfg['controllers']:
        if controller in ('map', 'lqr_map') and rail_map is None:
            p = rides['none']
            rmap = RailMap.from_ride(
                dt=p['dt'],
                height=p['height'],
                ay=p['m_ay'],
                atheta=p['m_atheta'],
                gap=p['m_gap'],
                l1=design['l1'],
                l2=design['l2'],
                source='the passive ride of this case',
            )
            rail_map = rmap.save(out / 'active' / 'rail_map.csv')
        rides[controller] = _ride(
            client,
            graph,
            out,
            controller,
            controller,
            car=car,
            design=design,
            survey=survey,
            acfg=acfg,
            rail_map=rail_map,
        )
    table = {}
    for controller, d in rides.items():
        fig = ride_figures(_Ride(d))
        table[controller] = {
            'a95_mg': fig.a95 / MG,
            'max_pkpk_mg': fig.max_pkpk / MG,
            'cycles': int(fig.cycles),
            'force_peak_n': float(np.max(fig.force_peak)),
            'force_rms_n': float(np.max(fig.force_rms)),
            'command_peak_n': float(np.max(np.abs(d['commands']))) if d['commands'].size else 0.0,
            'samples': int(d['t'].size),
            'round_trips_per_s': d['t'].size / max(d['wall_s'], 1e-9),
        }
    passive = table['none']['a95_mg']
    for row in table.values():
        row['a95_reduction'] = 1.0 - row['a95_mg'] / passive
    figures = _figures(out, rides, apply_exact)
    return {
        'table': table,
        'design': design,
        'design_source': source,
        'section_m': [start, start + length],
        'speed_m_s': float(acfg['speed']),
        'figures': [p.relative_to(out).as_posix() for p in figures],
        'bags': [d['bag'].relative_to(out).as_posix() for d in rides.values()],
        'rail_map': rail_map.relative_to(out).as_posix() if rail_map else '',
        'wall_s': round(time.monotonic() - t_start, 1),
    }


class _Ride:
    """What ride_figures reads of a ride: t, ay, force, command."""

    def __init__(self, d: dict):
        self.t, self.ay, self.force = d['t'], d['ay'], d['force']
        self.command = d['commands'] if d['commands'].shape == d['force'].shape else d['force']


def _figures(out: Path, rides: dict, apply_exact) -> list[Path]:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    figs = out / 'figures'
    figs.mkdir(parents=True, exist_ok=True)
    paths = []
    fig, ax = plt.subplots(figsize=(10, 4.2))
    for controller, colour in zip(rides, ('k', 'tab:orange', 'tab:blue', 'tab:green')):
        d = rides[controller]
        w = apply_exact(d['ay'], 1.0 / d['dt'], 'Wd')
        ax.plot(d['height'], w / MG, lw=0.5, color=colour, label=NAMES[controller])
    ax.set_xlabel('height of the car mass centre above the lowest landing [m]')
    ax.set_ylabel('side-to-side acceleration at the mass centre, Wd [mg]')
    ax.set_title('Active guides in the ROS graph: vibration against height, passive and active', fontsize=10)
    ax.legend(fontsize=8, ncol=4)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    p = figs / 'active_vibration_height.png'
    fig.savefig(p, dpi=130)
    plt.close(fig)
    paths.append(p)
    fig, axes = plt.subplots(
        len(rides) - 1, 1, figsize=(10, 2.0 * (len(rides) - 1)), sharex=True, squeeze=False
    )
    for ax, controller in zip(axes[:, 0], [c for c in rides if c != 'none']):
        d = rides[controller]
        for i in range(4):
            ax.plot(d['height'], d['force'][:, i], lw=0.5, label=f'shoe {i + 1}')
        ax.set_ylabel(f'{NAMES[controller]}\nforce [N]', fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=4)
    axes[0, 0].set_title(
        'Force acting on the car at shoes 1-4 (after the actuator model; skyhook and LQR push shoes 1, 3 '
        'and 2, 4 alike)',
        fontsize=10,
    )
    axes[-1, 0].set_xlabel('height of the car mass centre above the lowest landing [m]')
    fig.tight_layout()
    p = figs / 'active_forces.png'
    fig.savefig(p, dpi=130)
    plt.close(fig)
    paths.append(p)
    return paths


SOURCES = {
    'identified': 'identified from the ride case',
    'car file': "the car file's values: nothing identified",
}
"""Where the car the controllers are designed for comes from (the summary's ``design_source``)."""


def report_section(summary: dict) -> str:
    """Markdown section of the active case for report.md."""
    t = summary['table']
    d = summary['design']
    lo, hi = summary['section_m']
    source = summary.get('design_source', 'identified')
    if source not in SOURCES:
        raise ValueError(f'design_source must be one of {", ".join(SOURCES)}, got {source!r}')
    values = f'(k {d["k"]:.0f} N/m, c {d["c"]:.0f} N s/m)'
    if source == 'identified':
        design = (
            f'The controllers are designed for the identified car {values}; the simulator rides the '
            'measured one'
        )
    else:
        design = (
            'Nothing was identified (the ride case was skipped): the controllers are designed for the '
            f"car file's values {values}, the very car the simulator rides, so this is not a test of a "
            'controller on a car it was not designed for. The simulator rides it'
        )
    lines = [
        '## Active guides in the ROS graph: the measured car, passive and active',
        '',
        (
            f'The car of the ride settings (`ride.car`) over their rail from {lo:g} to {hi:g} m at '
            f'{summary["speed_m_s"]:g} m/s, '
            'ridden through rail_profile -> simulator (active) <-> guide_controller in lockstep (one '
            'guide/sensors and one guide/force per sample, every sample answered), recorded and analysed '
            f'from the bags. {design} with noisy '
            'sensors and the default actuator (2 ms, 20 Hz, 300 N); the rail map comes from the passive '
            "ride's recorded sensors."
        ),
        '',
        '| | Wd A95 [mg] | max pk-pk [mg] (pk-pk values) | A95 vs passive | peak force [N] | rms force [N] '
        '| lockstep [round trips/s] |',
        '|---|---|---|---|---|---|---|',
    ]
    for controller, row in t.items():
        cut = 'reference' if controller == 'none' else f'{-100 * row["a95_reduction"]:+.0f} %'
        lines.append(
            f'| {NAMES[controller]} | {row["a95_mg"]:.2f} | {row["max_pkpk_mg"]:.2f} ({row["cycles"]}) | '
            f'{cut} | '
            f'{row["force_peak_n"]:.0f} | {row["force_rms_n"]:.0f} | '
            f'{row["round_trips_per_s"]:.0f} |'
        )
    lines += [
        '',
        'The figures are taken after the first second of each ride (the controllers settling), over 3 s: '
        'a few peak-to-peak values, so A95 is close to the maximum.',
        '',
        '![vibration against height, passive and active](figures/active_vibration_height.png)',
        '',
        '![forces](figures/active_forces.png)',
        '',
        '- bags: '
        + ', '.join(f'[{p}]({p})' for p in summary['bags'])
        + (f'; rail map: [{summary["rail_map"]}]({summary["rail_map"]})' if summary['rail_map'] else ''),
        '',
    ]
    return '\n'.join(lines)
