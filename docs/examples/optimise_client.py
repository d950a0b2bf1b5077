"""Call the optimiser's ``~/optimise`` service from your own rclpy code (no ros2 CLI needed).

The pattern of ros2/examples' minimal client: create a client, wait for the service, send the
request, spin until the future completes. Fields left at zero or empty take the node's defaults
(``src/hsehv_opt/config/optimiser.yaml``); every field and its unit: docs/interfaces.md.

    source scripts/env.sh
    install/hsehv_opt/lib/hsehv_opt/optimiser &
    python docs/examples/optimise_client.py --population 40 --generations 100 --seed 1

Exit 0 with the chosen design, 1 when the optimiser answered ``success = false`` (its message is
printed), 2 when no optimiser answered in time.
"""

from __future__ import annotations

import argparse
import sys

import rclpy
from hsehv_msgs.srv import Optimise


def main(argv: list[str] | None = None) -> int:
    """Send one Optimise request and print the chosen design in SI units."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--service', default='/optimiser/optimise', help='service name')
    parser.add_argument('--population', type=int, default=0, help='population size; 0: the node default')
    parser.add_argument('--generations', type=int, default=0, help='generations; 0: the node default')
    parser.add_argument('--objective', default='', help='iso_max_pp, iso_a95, paper_pp or steady_pp')
    parser.add_argument('--seed', type=int, default=-1, help='random seed; negative: the node default')
    parser.add_argument('--timeout', type=float, default=300.0, help='longest wait for the answer [s]')
    args, ros_args = parser.parse_known_args(argv)

    rclpy.init(args=ros_args)
    node = rclpy.create_node('optimise_client')
    try:
        client = node.create_client(Optimise, args.service)
        if not client.wait_for_service(timeout_sec=30.0):
            print(f'no service {args.service} within 30 s: is the optimiser running?', file=sys.stderr)
            return 2
        request = Optimise.Request()
        request.population = args.population
        request.generations = args.generations
        request.objective = args.objective
        request.seed = args.seed
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=args.timeout)
        if not future.done():
            print(f'no answer from {args.service} within {args.timeout:g} s', file=sys.stderr)
            return 2
        response = future.result()
        if not response.success:
            print(f'optimise failed: {response.message}', file=sys.stderr)
            return 1
        d = response.chosen
        print(
            f'chosen: k {d.k:.1f} N/m, c {d.c:.1f} N s/m, L {d.shoe_distance:.3f} m; '
            f'd1 {d.d1:.4f} m/s^2 (surrogate), {response.chosen_d1_verified:.4f} m/s^2 (true model), '
            f'f1 {-d.d2:.3f} Hz'
        )
        print(f'{response.pareto_size} Pareto designs, {response.wall_time:.1f} s: {response.message}')
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
