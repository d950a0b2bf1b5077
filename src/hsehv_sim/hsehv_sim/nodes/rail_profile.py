"""rail_profile node: guide-rail deviation and car motion -> guide-shoe excitation.

Publishes ``shoe_excitation`` (hsehv_msgs/ShoeExcitation) at ``sample_rate`` simulated samples per
second, ``time_scale`` times faster than the wall clock. Service ``~/start_trip`` (std_srvs/Trigger)
starts the next trip; parameter changes are validated and apply from the next trip.

Start-up race: with ``auto_start`` the first trip starts only when every topic named in
``wait_for`` (``topic=count`` entries) has that many subscribers, so an analyser or a recorder
started after this node still sees the whole first trip; after ``wait_timeout`` seconds it starts
anyway and logs who is missing. Every trip carries a ``trip_id`` (its wall-clock start in ns), so a
restarted node's trip 1 is never mistaken for the old trip 1.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from hsehv_msgs.msg import ShoeExcitation
from rclpy.node import Node
from std_srvs.srv import Trigger

from hsehv_core.text import one_line
from hsehv_ros.entry import run
from hsehv_ros.graph import PublisherWatch
from hsehv_ros.parameters import Parameters, Spec, check_topic_name
from hsehv_ros.paths import PathRefused, check_readable
from hsehv_ros.publishing import refused, try_publish
from hsehv_ros.qos import STREAM_QOS
from hsehv_ros.stamps import from_ns

from ..errors import SimulatorError
from ..excitation import shoe_excitation
from ..motion import motion_from_config
from ..rail import profile_from_config

TICK = 0.005
"""Wall period of the publishing timer [s]; each tick publishes every sample that is due. The timer
is cancelled while there is nothing to do (the trip all published, no repeat, no trip waiting to
start; an idle tick costs a share of a core) and reset by ~/start_trip and by a parameter change."""
GRAPH_PERIOD = 1.0
"""Wall period of the graph checks (a second publisher on shoe_excitation) [s]."""
SETTLE = 0.5
"""Wall time between the wanted subscribers appearing on other topics and the first trip [s]: time for
the other publishers to match them. Not a guarantee under load: the simulator itself waits at a
trip's first sample until its writers have matched (hsehv_sim.nodes.simulator.MATCH_WAIT)."""
MAX_SURVEY_BYTES = 50_000_000
"""Largest rail survey file read [bytes]."""

PROFILES = ('sine', 'joints', 'random', 'survey')
MOTIONS = ('trip', 'constant')

SPECS = (
    Spec(
        name='sample_rate',
        description='excitation samples per simulated second',
        unit='Hz',
        low=1.0,
        high=100000.0,
    ),
    Spec(name='time_scale', description='simulated seconds per wall second', unit='1', low=0.01, high=1000.0),
    Spec(name='samples_per_message', description='excitation samples per published block', low=1, high=10000),
    Spec(
        name='auto_start',
        description='start the first trip by itself once the wait_for subscribers are there',
    ),
    Spec(
        name='wait_for',
        kind='str_list',
        description='topic=count entries: the first automatic trip waits until each topic has that many '
        'subscribers (e.g. shoe_excitation=1, car/imu=2, car/state=1)',
    ),
    Spec(
        name='wait_timeout',
        description='start the first automatic trip after this long even if subscribers '
        'are missing (logged); 0: wait forever',
        unit='s',
        low=0.0,
        high=86400.0,
    ),
    Spec(name='repeat', description='start the next trip by itself after `pause`'),
    Spec(name='pause', description='wall time between repeated trips', unit='s', low=0.0, high=3600.0),
    Spec(
        name='shoe_l1',
        description='mass centre to upper shoes (must match the simulated car)',
        unit='m',
        low=0.01,
        high=50.0,
    ),
    Spec(
        name='shoe_l2',
        description='mass centre to lower shoes (must match the simulated car)',
        unit='m',
        low=0.01,
        high=50.0,
    ),
    Spec(name='profile.type', description='rail profile', choices=PROFILES),
    Spec(
        name='profile.amplitude_left',
        description='left-rail amplitude A1 (sine)',
        unit='m',
        low=-0.1,
        high=0.1,
    ),
    Spec(
        name='profile.amplitude_right',
        description='right-rail amplitude A2 (sine)',
        unit='m',
        low=-0.1,
        high=0.1,
    ),
    Spec(name='profile.wavelength', description='rail wavelength (sine)', unit='m', low=0.01, high=1000.0),
    Spec(
        name='profile.step', description='joint step height, left rail (joints)', unit='m', low=-0.1, high=0.1
    ),
    Spec(
        name='profile.kink',
        description='bracket kink amplitude, left rail (joints)',
        unit='m',
        low=-0.1,
        high=0.1,
    ),
    Spec(
        name='profile.rail_length',
        description='rail length between joints (joints)',
        unit='m',
        low=0.1,
        high=100.0,
    ),
    Spec(
        name='profile.bracket_spacing', description='bracket spacing (joints)', unit='m', low=0.1, high=100.0
    ),
    Spec(
        name='profile.psd_level',
        description='displacement PSD at 0.2 cycles/m (random)',
        unit='m^2/(cycle/m)',
        low=1e-15,
        high=1.0,
    ),
    Spec(name='profile.seed', description='random seed (random)', low=0, high=2**31 - 1),
    Spec(name='profile.survey_path', description='CSV rail survey height,left,right in m (survey)'),
    Spec(
        name='survey_dirs',
        kind='str_list',
        description='directories a survey_path may lie in; empty: any readable regular file',
    ),
    Spec(name='motion.type', description='trip (jerk-limited, rest to rest) or constant', choices=MOTIONS),
    Spec(name='motion.travel', description='travel height (trip)', unit='m', low=0.1, high=2000.0),
    Spec(
        name='motion.speed',
        description='rated speed (trip) or constant speed',
        unit='m/s',
        low=0.01,
        high=30.0,
    ),
    Spec(
        name='motion.acceleration',
        description='maximum acceleration (trip)',
        unit='m/s^2',
        low=0.01,
        high=10.0,
    ),
    Spec(name='motion.jerk', description='maximum jerk (trip)', unit='m/s^3', low=0.01, high=50.0),
    Spec(name='motion.direction', description='+1 up, -1 down', low=-1, high=1),
    Spec(
        name='motion.dwell',
        description='time at rest before and after the trip',
        unit='s',
        low=0.0,
        high=60.0,
    ),
    Spec(
        name='motion.duration',
        description='length of a constant-speed run (constant)',
        unit='s',
        low=0.01,
        high=3600.0,
    ),
    Spec(
        name='motion.start_height',
        description='mass-centre height at the start',
        unit='m',
        low=-1000.0,
        high=3000.0,
    ),
)


def parse_wait_for(entries: list[str]) -> dict[str, int]:
    """``['car/imu=2', 'car/state']`` -> ``{'car/imu': 2, 'car/state': 1}``; ValueError with the reason."""
    wanted: dict[str, int] = {}
    for entry in entries:
        topic, sep, count = entry.strip().partition('=')
        topic = topic.strip()
        if not topic:
            raise ValueError(f'wait_for entry {entry!r}: expected topic=count')
        check_topic_name(topic, f'wait_for entry {entry!r}')
        try:
            n = int(count) if sep else 1
        except ValueError:
            raise ValueError(f'wait_for entry {entry!r}: the count must be an integer') from None
        if n < 0 or n > 1000:
            raise ValueError(f'wait_for entry {entry!r}: the count must be in 0..1000')
        wanted[topic] = n
    return wanted


def survey_path(p: dict) -> str:
    """The checked survey path of the parameters (PathRefused names the path and the reason)."""
    path = check_readable(p['profile.survey_path'], allowed_dirs=list(p['survey_dirs']))
    if path.stat().st_size > MAX_SURVEY_BYTES:
        raise PathRefused(
            f'{p["profile.survey_path"]}: larger than {MAX_SURVEY_BYTES} bytes, not a rail survey'
        )
    return str(path)


def build_trip(p: dict):
    """(profile, motion, l1, l2, dt) from a flat parameter dict; raises SimulatorError/ValueError.

    A survey path is checked and read whenever it is set, whatever profile.type says, so that a
    file that is not a rail survey is refused when it is named, not when a trip starts.
    """
    survey = None
    if p['profile.survey_path']:
        survey = profile_from_config({'type': 'survey', 'path': survey_path(p)})
    kind = p['profile.type']
    if kind == 'sine':
        profile = profile_from_config(
            {
                'type': 'sine',
                'amplitude_left': p['profile.amplitude_left'],
                'amplitude_right': p['profile.amplitude_right'],
                'wavelength': p['profile.wavelength'],
            }
        )
    elif kind == 'joints':
        profile = profile_from_config(
            {
                'type': 'joints',
                'step_left': p['profile.step'],
                'kink_left': p['profile.kink'],
                'rail_length': p['profile.rail_length'],
                'bracket_spacing': p['profile.bracket_spacing'],
            }
        )
    elif kind == 'random':
        profile = profile_from_config(
            {'type': 'random', 'psd_level': p['profile.psd_level'], 'seed': int(p['profile.seed'])}
        )
    elif survey is None:
        raise ValueError('profile.type survey needs profile.survey_path')
    else:
        profile = survey
    if p['motion.type'] == 'trip':
        mot = {
            'type': 'trip',
            'travel': p['motion.travel'],
            'speed': p['motion.speed'],
            'acceleration': p['motion.acceleration'],
            'jerk': p['motion.jerk'],
            'direction': int(p['motion.direction']),
            'dwell': p['motion.dwell'],
            'start_height': p['motion.start_height'],
        }
    else:
        mot = {
            'type': 'constant',
            'speed': p['motion.speed'] * (1 if p['motion.direction'] >= 0 else -1),
            'duration': p['motion.duration'],
            'start_height': p['motion.start_height'],
        }
    parse_wait_for(list(p['wait_for']))
    motion = motion_from_config(mot)
    return profile, motion, float(p['shoe_l1']), float(p['shoe_l2']), 1.0 / float(p['sample_rate'])


class RailProfileNode(Node):
    """Publishes the excitation of one trip after another."""

    def __init__(self, **kwargs):
        super().__init__('rail_profile', **kwargs)
        self.params = Parameters(
            self, SPECS, package='hsehv_sim', config_file='rail_profile.yaml', on_change=self._check
        )
        self.publisher = self.create_publisher(ShoeExcitation, 'shoe_excitation', STREAM_QOS)
        self.create_service(Trigger, '~/start_trip', self._on_start_trip)
        self.trip_number = 0
        self.trip_id = 0
        self.trip = None
        self.offset_ns = 0  # simulated time at the start of the current trip [ns]
        self.next_repeat_wall = None
        self.pending_auto_start = bool(self.params['auto_start'])
        self.wait_since = time.monotonic()
        self.wait_logged = False
        self.settle_until = None
        self.publishers_seen = PublisherWatch()
        self.timer = self.create_timer(TICK, self._on_tick)
        self.create_timer(GRAPH_PERIOD, self._check_graph)

    def _check(self, values: dict) -> str | None:
        try:
            build_trip(values)
        except (SimulatorError, ValueError) as exc:  # PathRefused is a ValueError
            return one_line(exc)
        if hasattr(self, 'timer'):
            self.timer.reset()  # repeat:=true may have given the idle node something to do
        return None

    # -- trips ------------------------------------------------------------------------------------
    def start_trip(self) -> str:
        """Prepare the whole excitation of the next trip and start publishing it."""
        p = dict(self.params.values)
        profile, motion, l1, l2, dt = build_trip(p)
        n = int(round(motion.duration / dt)) + 1
        t = np.arange(n) * dt
        height, speed, accel = motion.state(t)
        u, u_dot = shoe_excitation(profile, height, speed, l1, l2)
        if self.trip is not None:
            self.offset_ns += int(round((self.trip['t'][-1] + self.trip['dt']) * 1e9))
        self.trip_number += 1
        self.trip_id = max(time.time_ns(), self.trip_id + 1)
        self.trip = {
            't': t,
            'h': height,
            'v': speed,
            'a': accel,
            'u': u,
            'u_dot': u_dot,
            'dt': dt,
            'next': 0,
            'wall0': time.monotonic(),
            'scale': float(p['time_scale']),
        }
        self.next_repeat_wall = None
        self.timer.reset()
        msg = (
            f'trip {self.trip_number} (id {self.trip_id}): {n} samples, {motion.duration:.2f} s at '
            f'{1 / dt:g} Hz, time scale {self.trip["scale"]:g}'
        )
        self.get_logger().info(msg)
        return msg

    def _on_start_trip(self, request, response):
        if self.trip is not None and self.trip['next'] < self.trip['t'].size:
            response.success = False
            response.message = (
                f'trip {self.trip_number} is still running '
                f'({self.trip["next"]} of {self.trip["t"].size} samples sent)'
            )
            return response
        try:
            self.pending_auto_start = False
            response.message = self.start_trip()
            response.success = True
        except (SimulatorError, ValueError) as exc:
            response.success = False
            response.message = f'cannot start a trip: {one_line(exc)}'
        return response

    # -- the first trip waits for its subscribers --------------------------------------------------
    def missing_subscribers(self) -> list[str]:
        """``topic: have of want`` for every wait_for topic short of subscribers."""
        missing = []
        own = self.publisher.topic_name
        for topic, want in parse_wait_for(list(self.params['wait_for'])).items():
            name = self.resolve_topic_name(topic)
            have = self.publisher.get_subscription_count() if name == own else self.count_subscribers(name)
            if have < want:
                missing.append(f'{topic} {have} of {want}')
        return missing

    def _auto_start(self) -> None:
        missing = self.missing_subscribers()
        timeout = float(self.params['wait_timeout'])
        waited = time.monotonic() - self.wait_since
        if missing:
            self.settle_until = None
            if not self.wait_logged:
                self.wait_logged = True
                limit = f'up to {timeout:g} s' if timeout > 0 else 'with no time limit'
                self.get_logger().info(f'trip 1 waits for subscribers ({limit}): {", ".join(missing)}')
            if timeout > 0 and waited >= timeout:
                self.get_logger().warning(
                    f'starting trip 1 after {timeout:g} s without all its subscribers: '
                    f'{", ".join(missing)} (they miss the start of the trip)'
                )
                self.pending_auto_start = False
                self.start_trip()
            return
        others = [
            t
            for t in parse_wait_for(list(self.params['wait_for']))
            if self.resolve_topic_name(t) != self.publisher.topic_name
        ]
        if others and self.settle_until is None:
            self.settle_until = time.monotonic() + SETTLE
        if self.settle_until is not None and time.monotonic() < self.settle_until:
            return
        self.pending_auto_start = False
        wanted = ', '.join(self.params['wait_for']) or 'nobody'
        self.get_logger().info(f'subscribers present after {waited:.1f} s ({wanted}): trip 1 starts')
        self.start_trip()

    def _check_graph(self) -> None:
        topic = self.publisher.topic_name
        n = self.publishers_seen.update(topic, self.count_publishers(topic))
        if n:
            self.get_logger().warning(
                f'{n} publishers on {self.publisher.topic_name}: another rail_profile (or a bag replay) '
                'publishes there too, and a simulator would mix the two excitation streams'
            )

    # -- publishing -------------------------------------------------------------------------------
    def _on_tick(self) -> None:
        if self.pending_auto_start:
            try:
                self._auto_start()
            except (SimulatorError, ValueError) as exc:  # a survey file changed or vanished meanwhile
                self.pending_auto_start = False
                self.get_logger().error(f'cannot start trip 1: {one_line(exc)}')
        trip = self.trip
        if trip is None:
            if not self.pending_auto_start:
                self.timer.cancel()  # idle until ~/start_trip
            return
        n = trip['t'].size
        if trip['next'] >= n:
            if not self.params['repeat']:
                self.timer.cancel()  # idle until ~/start_trip or repeat:=true
            elif self.next_repeat_wall is None:
                self.next_repeat_wall = time.monotonic() + float(self.params['pause'])
            elif time.monotonic() >= self.next_repeat_wall:
                try:
                    self.start_trip()
                except (SimulatorError, ValueError) as exc:
                    self.next_repeat_wall = None
                    self.get_logger().error(f'cannot start the next trip: {one_line(exc)}')
            return
        due = (time.monotonic() - trip['wall0']) * trip['scale']
        block = int(self.params['samples_per_message'])
        while trip['next'] < n:
            end = min(n, trip['next'] + block)
            if end < n and (end - 1) * trip['dt'] > due:
                break  # the block's last sample is not due yet
            exc = try_publish(self.publisher, self._message(trip, trip['next'], end, n))
            if exc is not None:
                # refused (the writer's history full of unacknowledged blocks: a subscriber behind):
                # kept for the next tick, never skipped; said once a trip
                if not trip.get('refused'):
                    trip['refused'] = True
                    self.get_logger().warning(f'{refused(self.publisher, exc)} (trip {self.trip_number})')
                return
            trip['next'] = end

    def _message(self, trip: dict, first: int, end: int, n: int) -> ShoeExcitation:
        msg = ShoeExcitation()
        msg.header.stamp = from_ns(self.offset_ns + int(round(trip['t'][first] * 1e9)))
        msg.header.frame_id = 'hoistway'
        msg.trip = self.trip_number
        msg.trip_id = self.trip_id
        msg.trip_samples = n
        msg.first_sequence = first
        msg.dt = trip['dt']
        part = slice(first, end)
        msg.trip_time = trip['t'][part]
        msg.car_height = trip['h'][part]
        msg.car_speed = trip['v'][part]
        msg.car_acceleration = trip['a'][part]
        msg.displacement = trip['u'][part].ravel()
        msg.velocity = trip['u_dot'][part].ravel()
        msg.trip_end = end == n
        return msg


def main(args=None):
    """Entry point of ``ros2 run hsehv_sim rail_profile``."""
    sys.exit(run(RailProfileNode, name='rail_profile', args=args, startup_errors=(SimulatorError,)))


if __name__ == '__main__':
    main()
