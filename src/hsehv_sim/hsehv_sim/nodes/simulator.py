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
"""

from __future__ import annotations

import math
import sys

import numpy as np
from hsehv_msgs.msg import CarState, ShoeExcitation
from rclpy.node import Node
from sensor_msgs.msg import Imu

from hsehv_ros.entry import run
from hsehv_ros.graph import PublisherWatch
from hsehv_ros.parameters import Parameters, Spec
from hsehv_ros.qos import STREAM_QOS
from hsehv_ros.stamps import from_ns, to_ns

from ..car import CAR_RANGES, CarParameters
from ..errors import SimulatorError
from ..pim import StreamingIntegrator
from ..statespace import CarSystem, point_row

GRAPH_PERIOD = 0.5
"""Wall period of the graph checks: excitation publisher gone, second publishers [s]."""

DESIGN = tuple(
    Spec(name=name, description=description, unit=unit, low=CAR_RANGES[name][0], high=CAR_RANGES[name][1])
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
)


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

    def __init__(self):
        super().__init__('simulator')
        self.params = Parameters(
            self, SPECS, package='hsehv_sim', config_file='simulator.yaml', on_change=self._check
        )
        self.imu_pub = self.create_publisher(Imu, 'car/imu', STREAM_QOS)
        self.state_pub = self.create_publisher(CarState, 'car/state', STREAM_QOS)
        self.sub = self.create_subscription(
            ShoeExcitation, 'shoe_excitation', self._on_excitation, STREAM_QOS
        )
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
        }
        self.publishers_seen = PublisherWatch()
        self.create_timer(GRAPH_PERIOD, self._check_graph)
        car = car_from(self.params.values)
        self.get_logger().info(f'design {car.as_dict()}; applies to each trip from its first sample')

    @staticmethod
    def _check(values: dict) -> str | None:
        try:
            car_from(values)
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
        self.get_logger().info(
            f'trip {msg.trip} (id {msg.trip_id}): k={car.k:g} N/m c={car.c:g} N s/m '
            f'L={car.L:g} m load={car.load:g} kg, dt={msg.dt:g} s'
        )

    def _end_early(self, why: str) -> None:
        """Close the open trip that stopped short of its samples: log it, publish the marker block."""
        self.open = False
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
        self.state_pub.publish(st)

    def _on_excitation(self, msg: ShoeExcitation) -> None:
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
        r = self.system.load(u.reshape(count, 4), u_dot.reshape(count, 4))
        z, dz = self.integrator.push(r, skipped=skipped)
        self.expected = msg.first_sequence + count
        self.stats['samples'] += count
        self._publish(msg, z, dz)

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
            self.imu_pub.publish(imu)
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
        self.state_pub.publish(st)
        if msg.trip_end:
            self.open = False
            s = self.stats
            short = ''
            if self.trip_samples and self.expected < self.trip_samples:
                s['incomplete'] += 1
                short = f'; ended early at {self.expected} of {self.trip_samples} samples (incomplete)'
            log = self.get_logger().warning if short else self.get_logger().info
            log(
                f'trip {msg.trip} done: {s["samples"]} samples so far, {s["dropped"]} missing, '
                f'{s["out_of_order"]} out of order, {s["rejected"]} rejected{short}'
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
