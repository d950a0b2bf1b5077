"""simulator node: integrates the car model under the guide-shoe excitation it receives.

Subscribes ``shoe_excitation`` (hsehv_msgs/ShoeExcitation); per sample publishes ``car/imu``
(sensor_msgs/Imu: linear_acceleration.y = horizontal acceleration at the floor point, .z = the trip's
vertical acceleration without gravity, .x = 0; orientation unknown) and per excitation block one
``car/state`` (hsehv_msgs/CarState). Design parameters are validated on change and apply from the
next trip.

Trips are told apart by their ``trip_id`` (the wall-clock start rail_profile gives them), so the
first trip of a restarted rail_profile is a new trip, not an out-of-order block. A trip that ends
before its ``trip_samples`` (rail_profile stopped or killed, a new trip began) is logged and closed
with a CarState block that holds no samples, ``trip_end = true`` and ``first_sequence`` = the
samples the trip got, so that ``first_sequence < trip_samples`` tells subscribers it is incomplete.

Active mode (``active: true``; the active guide of issue 18, docs/control.md): the car carries an
actuator at each shoe (:class:`hsehv_sim.active.actuator.ActuatorModel`: ``force_limit``,
``actuator_delay``, ``actuator_bandwidth``) and the guide sensors
(:class:`hsehv_sim.active.sensors.GuideSensorModel`: ``sensor_*_noise``, ``sensor_seed``), stepped sample by
sample by :class:`hsehv_sim.active.plant.ActiveRide` (the same stepper as ``python -m hsehv_control
evaluate``). Each sample it publishes ``guide/sensors`` (hsehv_msgs/GuideSensors, ``sequence`` = the
sample's index in the trip) and waits for the ``guide/force`` (hsehv_msgs/GuideForce) with that
sequence and stamp, at most ``answer_timeout`` wall seconds, taking it directly from the subscription
(:class:`hsehv_ros.lockstep.DirectSubscription`). No answer in time, no guide controller on the topic
or a non-finite answer: zero force is commanded for that sample, counted (CarState
``force_missing``) and warned (throttled); after MISSES_TO_PASSIVE answers in a row that did not come,
the rest of the trip rides passive without waiting (a controller killed mid-trip cannot stall the
graph). Stale answers (an earlier sample's) are discarded and counted. CarState carries the force
that acted on the car at each sample (``force``) and ``active = true``. The Imu of a sample is
published while the controller works on the next one; the excitation callback of an active trip
takes the blocks already received itself (up to DRAIN_PERIOD), without an executor round each.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from hsehv_msgs.msg import CarState, GuideForce, GuideSensors, ShoeExcitation
from rclpy.node import Node
from sensor_msgs.msg import Imu

from hsehv_ros.entry import run
from hsehv_ros.graph import PublisherWatch
from hsehv_ros.lockstep import FORCE_TOPIC, LOCKSTEP_QOS, SENSORS_TOPIC, DirectSubscription
from hsehv_ros.parameters import Parameters, Spec
from hsehv_ros.publishing import publish_waiting
from hsehv_ros.qos import STREAM_QOS
from hsehv_ros.stamps import from_ns, to_ns

from ..active.actuator import FORCE_LIMIT_RANGE, ActuatorModel
from ..active.plant import ActiveRide
from ..active.sensors import GuideSensorModel
from ..car import CarParameters, car_range
from ..errors import SimulatorError
from ..pim import StreamingIntegrator
from ..statespace import CarSystem, point_row

GRAPH_PERIOD = 0.5
"""Wall period of the graph checks: excitation publisher gone, second publishers [s]."""
MATCH_WAIT = 2.0
"""Longest wall-clock wait at a trip's first sample for the car/imu and car/state writers to match
every subscriber the graph shows [s]: a subscriber on the graph is not yet matched by this process's
writer, and what the writer sends before it matches is never delivered to it (volatile). rail_profile's
wait_for counts the graph, and its 0.5 s settle time was not always enough on a loaded machine (a
recorder's bag then lacked the first 0.28 s of the trip)."""
MISSES_TO_PASSIVE = 2
"""Answers in a row that did not come within answer_timeout before the rest of the trip rides passive."""
WARN_PERIOD = 5.0
"""Least wall time between two warnings of one kind about the guide controller's answers [s]."""
DRAIN_PERIOD = 0.05
"""Longest wall time the excitation callback of an active trip goes on taking the blocks already
received before it returns to the executor (timers, parameter services) [s]: one executor round per
block cost about as much as the block's ten round trips' own Python work."""

DESIGN = tuple(
    Spec(name=name, description=description, unit=unit, **car_range(name))
    for name, description, unit in (
        ('m', 'empty car mass', 'kg'),
        ('J', 'moment of inertia about the mass centre', 'kg m^2'),
        ('k', 'guide-shoe stiffness', 'N/m'),
        ('c', 'guide-shoe damping', 'N s/m'),
        ('l1', 'mass centre to upper shoes', 'm'),
        ('l2', 'mass centre to lower shoes', 'm'),
        ('load', 'passenger load added to the mass', 'kg'),
    )
)
"""The car, with the ranges of :data:`hsehv_sim.car.CAR_RANGES` (the optimiser checks against them too)."""

SPECS = DESIGN + (
    Spec(
        name='floor_point',
        description='height above the mass centre where the Imu acceleration is taken',
        unit='m',
        low=-50.0,
        high=50.0,
    ),
    Spec(name='frame_id', description='frame of the published Imu and CarState'),
    Spec(
        name='initial_state',
        choices=('equilibrium', 'rest'),
        description='state at each trip start: equilibrium (static, on the shoes) or rest (y = theta = 0)',
    ),
    Spec(
        name='active',
        description='active guide: actuators and sensors at the shoes, answered in lockstep by a '
        'guide_controller',
    ),
    Spec(
        name='force_limit',
        description='largest force of an actuator (active)',
        unit='N',
        low=FORCE_LIMIT_RANGE[0],
        high=FORCE_LIMIT_RANGE[1],
    ),
    Spec(
        name='actuator_delay',
        description='transport delay of the actuators, a whole number of samples (active)',
        unit='s',
        low=0.0,
        high=1.0,
    ),
    Spec(
        name='actuator_bandwidth',
        description='corner of the actuators first-order lag (active)',
        unit='Hz',
        low=0.0,
        high=1.0e5,
    ),
    Spec(
        name='sensor_ay_noise',
        description='accelerometer noise at the mass centre (active)',
        unit='m/s^2 rms',
        low=0.0,
        high=100.0,
    ),
    Spec(
        name='sensor_atheta_noise',
        description='angular-acceleration sensor noise (active)',
        unit='rad/s^2 rms',
        low=0.0,
        high=100.0,
    ),
    Spec(name='sensor_gap_noise', description='gap sensor noise (active)', unit='m rms', low=0.0, high=0.1),
    Spec(
        name='sensor_seed',
        description='seed of the sensor noise, the same each trip (active)',
        low=0,
        high=2**31 - 1,
    ),
    Spec(
        name='answer_timeout',
        description='longest wall-clock wait for the guide controller to answer one sample (active)',
        unit='s',
        low=0.001,
        high=60.0,
    ),
)


def active_parts(values: dict, car: CarParameters, dt: float) -> tuple[ActuatorModel, GuideSensorModel]:
    """The actuators and sensors of the parameters at sample period ``dt``; SimulatorError if invalid."""
    actuator = ActuatorModel(
        dt=dt,
        delay_s=values['actuator_delay'],
        bandwidth_hz=values['actuator_bandwidth'],
        force_limit=values['force_limit'],
    )
    sensors = GuideSensorModel(
        car=car,
        dt=dt,
        ay_noise=values['sensor_ay_noise'],
        atheta_noise=values['sensor_atheta_noise'],
        gap_noise=values['sensor_gap_noise'],
        seed=int(values['sensor_seed']),
    )
    return actuator, sensors


def car_from(values: dict) -> CarParameters:
    """The car of a parameter set; SimulatorError with the reason if it is not physical."""
    return CarParameters(
        m=values['m'],
        J=values['J'],
        k=values['k'],
        c=values['c'],
        l1=values['l1'],
        l2=values['l2'],
        load=values['load'],
    ).validate()


class SimulatorNode(Node):
    """Streams the excitation through :class:`hsehv_sim.pim.StreamingIntegrator`."""

    def __init__(self, **kwargs):
        super().__init__('simulator', **kwargs)
        self.params = Parameters(
            self, SPECS, package='hsehv_sim', config_file='simulator.yaml', on_change=self._check
        )
        self.imu_pub = self.create_publisher(Imu, 'car/imu', STREAM_QOS)
        self.state_pub = self.create_publisher(CarState, 'car/state', STREAM_QOS)
        self.sub = self.create_subscription(
            ShoeExcitation, 'shoe_excitation', self._on_excitation, STREAM_QOS
        )
        self.sensors_pub = self.create_publisher(GuideSensors, SENSORS_TOPIC, LOCKSTEP_QOS)
        self.force_sub = DirectSubscription(self, GuideForce, FORCE_TOPIC, LOCKSTEP_QOS)
        self.active = False  # the current trip rides the active guide
        self.key = None  # (trip_id, trip) of the current trip
        self.open = False  # the current trip has not ended yet
        self.skipped_key = None
        self.expected = 0
        self.trip_samples = 0
        self.next_stamp_ns = 0
        self.integrator = None
        self.stats = {
            'samples': 0,
            'dropped': 0,
            'out_of_order': 0,
            'rejected': 0,
            'trips': 0,
            'incomplete': 0,
            'answered': 0,
            'unanswered': 0,
            'non_finite': 0,
            'stale': 0,
        }
        self.publishers_seen = PublisherWatch()
        self.create_timer(GRAPH_PERIOD, self._check_graph)
        car = car_from(self.params.values)
        mode = 'active guide (answers on guide/force)' if self.params['active'] else 'passive guide'
        self.get_logger().info(f'design {car.as_dict()}, {mode}; applies to each trip from its first sample')

    @staticmethod
    def _check(values: dict) -> str | None:
        try:
            car = car_from(values)
            if values['active']:
                active_parts(values, car, 1.0e-3)
        except (SimulatorError, ValueError) as exc:
            return str(exc)
        return None

    # -- trips ------------------------------------------------------------------------------------
    def _start_trip(self, msg: ShoeExcitation) -> None:
        p = self.params.values
        car = car_from(p)
        self.system = CarSystem(car)
        self.integrator = StreamingIntegrator(self.system.h, msg.dt, start=str(p['initial_state']))
        self.floor_point = float(p['floor_point'])
        self.frame_id = str(p['frame_id'])
        self.row = point_row(self.floor_point)
        self.imu = Imu()
        self.imu.header.frame_id = self.frame_id
        self.imu.orientation_covariance[0] = -1.0  # orientation not provided
        self.key = (msg.trip_id, msg.trip)
        self.trip = msg.trip
        self.trip_id = msg.trip_id
        self.trip_samples = int(msg.trip_samples)
        self.open = True
        self.dt = msg.dt
        self.expected = 0
        self.stats['trips'] += 1
        self.active = bool(p['active'])
        if self.active:
            self._start_active(p, car, msg.dt)
        self._await_matches(msg.trip)
        self.get_logger().info(
            f'trip {msg.trip} (id {msg.trip_id}): k={car.k:g} N/m c={car.c:g} N s/m '
            f'L={car.L:g} m load={car.load:g} kg, dt={msg.dt:g} s' + (', active guide' if self.active else '')
        )

    def _await_matches(self, trip: int) -> None:
        """Wait (at most :data:`MATCH_WAIT`) until the output writers have matched the subscribers the
        graph shows, so that they get the trip from its first sample; say so if they did not."""
        end = time.monotonic() + MATCH_WAIT
        for pub in (self.imu_pub, self.state_pub):
            want = self.count_subscribers(pub.topic_name)
            while pub.get_subscription_count() < want and time.monotonic() < end:
                time.sleep(0.005)
            have = pub.get_subscription_count()
            if have < want:
                self.get_logger().warning(
                    f'{pub.topic_name}: {have} of {want} subscribers matched {MATCH_WAIT:g} s into trip '
                    f'{trip}: the others miss its start (or ask for a QoS the writer does not offer)'
                )

    def _start_active(self, p: dict, car: CarParameters, dt: float) -> None:
        try:
            actuator, sensors = active_parts(p, car, dt)
            start = str(p['initial_state'])
            self.ride = ActiveRide(car, dt=dt, actuator=actuator, sensors=sensors, start=start)
        except SimulatorError as exc:
            self.active = False
            self.get_logger().error(
                f'active guide impossible at dt={dt:g} s ({exc}): this trip rides passive'
            )
            return
        self.answer_timeout = float(p['answer_timeout'])
        self.command = None  # the answer to the last reading, applied at the next step
        self.ride_started = False
        self.rows_out = 0  # rows of the ride already published
        # the rows not yet published: (stamp [ns], trip time, speed, acceleration, answer missing)
        self.meta: list[tuple[int, float, float, float, bool]] = []
        self.misses_in_row = 0
        self.given_up = False
        self.imu_out = 0  # rows of the ride whose Imu is published
        self.floor: list[float] = []  # floor acceleration of the rows published as Imu, not yet in a CarState
        self.ask = GuideSensors()
        self.ask.header.frame_id = self.frame_id
        self.ask.dt = float(dt)

    def _end_early(self, why: str) -> None:
        """Close the open trip that stopped short of its samples: log it, publish the marker block."""
        self.open = False
        if self.active and self.ride_started and self.command is not False:
            self.ride.finish(self.command)  # the last reading's answer: its row is complete
            self.command = False
            self._publish_active(trip_end=False)
        self.stats['incomplete'] += 1
        total = f'{self.trip_samples}' if self.trip_samples else 'an unknown number of'
        self.get_logger().warning(
            f'trip {self.trip} (id {self.trip_id}) ended early: {self.expected} of {total} '
            f'samples ({why}); published as incomplete'
        )
        st = CarState()
        st.header.stamp = from_ns(self.next_stamp_ns)
        st.header.frame_id = self.frame_id
        st.trip = self.trip
        st.trip_id = self.trip_id
        st.trip_samples = self.trip_samples
        st.first_sequence = self.expected
        st.dt = self.dt
        st.floor_point_offset = self.floor_point
        st.trip_end = True
        publish_waiting(self.state_pub, st, node=self)

    def _on_excitation(self, msg: ShoeExcitation) -> None:
        self._excitation(msg)
        end = time.monotonic() + DRAIN_PERIOD
        while self.active and self.open and time.monotonic() < end:
            try:
                with self.sub.handle:
                    got = self.sub.handle.take_message(ShoeExcitation, False)
            except Exception:  # the node is going down: the executor stops too
                return
            if got is None:
                return
            self._excitation(got[0])

    def _excitation(self, msg: ShoeExcitation) -> None:
        count = len(msg.trip_time)
        u = np.asarray(msg.displacement, dtype=float)
        u_dot = np.asarray(msg.velocity, dtype=float)
        fields = (msg.car_height, msg.car_speed, msg.car_acceleration)
        if (
            count == 0
            or u.size != 4 * count
            or u_dot.size != 4 * count
            or any(len(f) != count for f in fields)
        ):
            self._reject(
                msg,
                f'inconsistent block: {count} times, {u.size} displacements, '
                f'{u_dot.size} velocities (4 per sample expected)',
            )
            return
        if not (
            np.all(np.isfinite(u)) and np.all(np.isfinite(u_dot)) and math.isfinite(msg.dt) and msg.dt > 0.0
        ):
            self._reject(msg, 'non-finite values or dt <= 0')
            return
        if msg.trip_samples and msg.first_sequence + count > msg.trip_samples:
            self._reject(
                msg,
                f'samples {msg.first_sequence}..{msg.first_sequence + count - 1} beyond the '
                f'{msg.trip_samples} of the trip',
            )
            return
        skipped = 0
        key = (msg.trip_id, msg.trip)
        if key != self.key:
            if self.open:
                self._end_early(f'trip {msg.trip} (id {msg.trip_id}) began')
            if msg.first_sequence != 0:
                self.stats['out_of_order'] += count
                if self.skipped_key != key:
                    self.skipped_key = key
                    self.get_logger().warning(
                        f'joined trip {msg.trip} (id {msg.trip_id}) at sample '
                        f'{msg.first_sequence}, after its start; its samples are ignored '
                        'until the next trip'
                    )
                return
            self._start_trip(msg)
        elif not self.open:
            self.stats['out_of_order'] += count
            self.get_logger().warning(
                f'block at sample {msg.first_sequence} of trip {msg.trip} after its end; ignored'
            )
            return
        elif msg.first_sequence < self.expected:
            self.stats['out_of_order'] += count
            self.get_logger().warning(
                f'out-of-order block at sample {msg.first_sequence} (expected {self.expected}); ignored'
            )
            return
        elif abs(msg.dt - self.dt) > 1e-12:
            self._reject(msg, f'sample period changed within trip {msg.trip}')
            return
        elif msg.first_sequence > self.expected:
            skipped = msg.first_sequence - self.expected
            self.stats['dropped'] += skipped
            self.get_logger().warning(
                f'{skipped} excitation samples missing before {msg.first_sequence} in '
                f'trip {msg.trip}; integrating across the gap'
            )
        if self.active:
            self._active_block(msg, u.reshape(count, 4), u_dot.reshape(count, 4))
            return
        r = self.system.load(u.reshape(count, 4), u_dot.reshape(count, 4))
        z, dz = self.integrator.push(r, skipped=skipped)
        self.expected = msg.first_sequence + count
        self.stats['samples'] += count
        self._publish(msg, z, dz)

    # -- active guide -----------------------------------------------------------------------------
    def _active_block(self, msg: ShoeExcitation, u: np.ndarray, u_dot: np.ndarray) -> None:
        """Step the active car through the block, one lockstep round trip per sample."""
        ride = self.ride
        t0_ns = to_ns(msg.header.stamp)
        dt_ns = msg.dt * 1e9
        height, speed, accel, times = msg.car_height, msg.car_speed, msg.car_acceleration, msg.trip_time
        for i in range(u.shape[0]):
            h, v = float(height[i]), float(speed[i])
            if not self.ride_started:
                reading = ride.start(u=u[i], v=u_dot[i], height=h, speed=v)
                self.ride_started = True
            else:
                reading = ride.advance(self.command, u=u[i], v=u_dot[i], height=h, speed=v)
            stamp_ns = t0_ns + int(round(i * dt_ns))
            self.command = self._ask(msg.first_sequence + i, stamp_ns, reading)
            self.meta.append((stamp_ns, float(times[i]), v, float(accel[i]), self.command is None))
        self.expected = msg.first_sequence + u.shape[0]
        self.stats['samples'] += u.shape[0]
        if msg.trip_end:
            ride.finish(self.command)
            self.command = False
        self._publish_active(trip_end=msg.trip_end)
        if msg.trip_end:
            self._trip_done(msg)

    def _ask(self, sequence: int, stamp_ns: int, reading) -> np.ndarray | None:
        """Publish the reading, wait for its answer; the command, or None (zero force held)."""
        s = self.stats
        log = self.get_logger()
        if self.given_up:
            s['unanswered'] += 1
            return None
        if self.sensors_pub.get_subscription_count() == 0:
            s['unanswered'] += 1
            log.warning(
                f'no guide controller subscribes {self.sensors_pub.topic_name}: sample {sequence} of trip '
                f'{self.trip} held at zero force ({s["unanswered"]} unanswered so far)',
                throttle_duration_sec=WARN_PERIOD,
            )
            return None
        if self.force_sub.publisher_count() == 0:
            # a controller subscribed, its guide/force not matched with us yet (discovery): give it
            # the answer time to match, else its answer would be lost
            end = time.monotonic() + self.answer_timeout
            while self.force_sub.publisher_count() == 0 and time.monotonic() < end:
                time.sleep(0.01)
        ask = self.ask
        ask.header.stamp.sec, ask.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        ask.sequence = sequence
        ask.car_height = reading.car_height
        ask.car_speed = reading.car_speed
        ask.ay = reading.ay
        ask.atheta = reading.atheta
        ask.gap = reading.gap
        publish_waiting(self.sensors_pub, ask, node=self)
        self._publish_imus()  # while the controller works out its answer
        sec, nsec = ask.header.stamp.sec, ask.header.stamp.nanosec
        take = self.force_sub.take_within
        end = time.monotonic() + self.answer_timeout
        while True:
            got = take(max(0.0, end - time.monotonic()))
            if got is None:
                break
            if got.sequence == sequence and got.header.stamp.sec == sec and got.header.stamp.nanosec == nsec:
                force = got.force
                if not math.isfinite(sum(force.tolist())):  # Python floats: any NaN or inf
                    s['non_finite'] += 1
                    log.warning(
                        f'non-finite guide force for sample {sequence} of trip {self.trip}: zero force held '
                        f'({s["non_finite"]} so far)',
                        throttle_duration_sec=WARN_PERIOD,
                    )
                    self.misses_in_row = 0
                    return None
                s['answered'] += 1
                self.misses_in_row = 0
                return np.array(force, dtype=float)
            s['stale'] += 1  # an answer to an earlier sample that came too late
        s['unanswered'] += 1
        self.misses_in_row += 1
        log.warning(
            f'no guide force for sample {sequence} of trip {self.trip} within {self.answer_timeout:g} s: '
            f'zero force held ({s["unanswered"]} unanswered so far)',
            throttle_duration_sec=WARN_PERIOD,
        )
        if self.misses_in_row >= MISSES_TO_PASSIVE:
            self.given_up = True
            log.warning(
                f'{self.misses_in_row} guide forces in a row did not come: the rest of trip {self.trip} '
                'rides passive (zero force, no waiting)'
            )
        return None

    def _publish_active(self, *, trip_end: bool) -> None:
        """Publish the completed rows of the ride not yet published: Imu per sample, one CarState."""
        rows = self.ride.rows
        first, end = self.rows_out, len(rows)
        if end <= first:
            return
        self._publish_imus()
        meta, self.meta = self.meta[: end - first], self.meta[end - first :]
        n = end - first
        floor_acc = np.array(self.floor[:n])
        del self.floor[:n]
        z = np.empty((n, 4))
        acc = np.empty((n, 2))
        force = np.empty((n, 4))
        for j in range(n):
            # ActiveRide rows: (height, speed, w, force, command, state, acceleration, ay, atheta, gap)
            row = rows[first + j]
            force[j] = row[3]
            z[j] = row[5]
            acc[j] = row[6]
        self.next_stamp_ns = meta[-1][0] + int(round(self.dt * 1e9))
        st = CarState()
        st.header.stamp = from_ns(meta[0][0])
        st.header.frame_id = self.frame_id
        st.trip = self.trip
        st.trip_id = self.trip_id
        st.trip_samples = self.trip_samples
        st.first_sequence = first
        st.dt = self.dt
        st.floor_point_offset = self.floor_point
        st.trip_time = [m[1] for m in meta]
        st.y, st.theta, st.y_dot, st.theta_dot = (np.ascontiguousarray(z[:, j]) for j in range(4))
        st.y_ddot = np.ascontiguousarray(acc[:, 0])
        st.theta_ddot = np.ascontiguousarray(acc[:, 1])
        st.floor_acceleration = floor_acc
        st.car_speed = [m[2] for m in meta]
        st.car_acceleration = [m[3] for m in meta]
        st.trip_end = trip_end
        st.active = True
        st.force = force.ravel()
        st.force_missing = sum(1 for m in meta if m[4])
        publish_waiting(self.state_pub, st, node=self)
        self.rows_out = end

    def _publish_imus(self) -> None:
        """Publish the Imu of every completed row of the ride not yet published (one per sample)."""
        rows = self.ride.rows
        first, end = self.imu_out, len(rows)
        if first >= end:
            return
        imu = self.imu
        stamp = imu.header.stamp
        meta, base = self.meta, self.rows_out
        point = self.row.tolist()
        for k in range(first, end):
            row = rows[k]
            m = meta[k - base]
            acc = row[6].tolist()
            floor = acc[0] * point[0] + acc[1] * point[1]
            self.floor.append(floor)
            stamp.sec, stamp.nanosec = divmod(m[0], 1_000_000_000)
            imu.angular_velocity.x = float(row[5][3])
            imu.linear_acceleration.y = floor
            imu.linear_acceleration.z = m[3]
            publish_waiting(self.imu_pub, imu, node=self)
        self.imu_out = end

    def _reject(self, msg: ShoeExcitation, reason: str) -> None:
        self.stats['rejected'] += 1
        self.get_logger().warning(
            f'rejected excitation block at sample {msg.first_sequence} of trip '
            f'{msg.trip}: {reason} ({self.stats["rejected"]} rejected so far)'
        )

    def _publish(self, msg: ShoeExcitation, z: np.ndarray, dz: np.ndarray) -> None:
        floor_acc = dz[:, 2:] @ self.row
        t0_ns = to_ns(msg.header.stamp)
        dt_ns = msg.dt * 1e9
        imu = self.imu  # one message object, refilled per sample: about 2x faster than new ones
        stamp = imu.header.stamp
        for i in range(floor_acc.size):
            stamp.sec, stamp.nanosec = divmod(t0_ns + int(round(i * dt_ns)), 1_000_000_000)
            imu.angular_velocity.x = float(z[i, 3])  # rotation of the car in the y-z plane [rad/s]
            imu.linear_acceleration.y = float(floor_acc[i])
            imu.linear_acceleration.z = float(msg.car_acceleration[i])
            publish_waiting(self.imu_pub, imu, node=self)
        self.next_stamp_ns = t0_ns + int(round(floor_acc.size * dt_ns))
        st = CarState()
        st.header = msg.header
        st.header.frame_id = self.frame_id
        st.trip = msg.trip
        st.trip_id = msg.trip_id
        st.trip_samples = msg.trip_samples
        st.first_sequence = msg.first_sequence
        st.dt = msg.dt
        st.floor_point_offset = self.floor_point
        st.trip_time = msg.trip_time
        st.y, st.theta, st.y_dot, st.theta_dot = (np.ascontiguousarray(z[:, j]) for j in range(4))
        st.y_ddot = np.ascontiguousarray(dz[:, 2])
        st.theta_ddot = np.ascontiguousarray(dz[:, 3])
        st.floor_acceleration = floor_acc
        st.car_speed = msg.car_speed
        st.car_acceleration = msg.car_acceleration
        st.trip_end = msg.trip_end
        publish_waiting(self.state_pub, st, node=self)
        if msg.trip_end:
            self._trip_done(msg)

    def _trip_done(self, msg: ShoeExcitation) -> None:
        self.open = False
        s = self.stats
        short = ''
        if self.trip_samples and self.expected < self.trip_samples:
            s['incomplete'] += 1
            short = f'; ended early at {self.expected} of {self.trip_samples} samples (incomplete)'
        log = self.get_logger().warning if short else self.get_logger().info
        guide = ''
        if self.active:
            guide = (
                f'; guide: {s["answered"]} answered, {s["unanswered"]} unanswered, {s["non_finite"]} '
                f'non-finite, {s["stale"]} stale so far'
            )
        log(
            f'trip {msg.trip} done: {s["samples"]} samples so far, {s["dropped"]} missing, '
            f'{s["out_of_order"]} out of order, {s["rejected"]} rejected{guide}{short}'
        )

    # -- graph ------------------------------------------------------------------------------------
    def _check_graph(self) -> None:
        if self.open and self.sub.get_publisher_count() == 0:
            self._end_early('no publisher on shoe_excitation any more')
        for topic, what in (
            (self.imu_pub.topic_name, 'another simulator (or a bag replay)'),
            (self.state_pub.topic_name, 'another simulator (or a bag replay)'),
            (self.sub.topic_name, 'another rail_profile (or a bag replay)'),
        ):
            n = self.publishers_seen.update(topic, self.count_publishers(topic))
            if n:
                self.get_logger().warning(
                    f'{n} publishers on {topic}: {what} publishes there too; '
                    'subscribers would mix the streams'
                )


def main(args=None):
    """Entry point of ``ros2 run hsehv_sim simulator``."""
    sys.exit(run(SimulatorNode, name='simulator', args=args, startup_errors=(SimulatorError,)))


if __name__ == '__main__':
    main()
