"""Feed a controller node a bag's sensor topics open loop and compare its commands."""

import os
import sys
from pathlib import Path

from sus.cli.arguments import domain_id, positive_float, run_domains


def add_arguments(parser):
    parser.add_argument('bag', type=Path, help='bag recorded with the plant and a controller')
    parser.add_argument('--controller', required=True, metavar='LAW',
                        help='law the controller node runs (config/controllers.yaml)')
    parser.add_argument('--tolerance', type=positive_float, default=1e-6, metavar='A',
                        help='largest accepted current difference [A] (default: %(default)s)')
    parser.add_argument('--timeout', type=positive_float, default=2.0, metavar='S',
                        help='wait per sample for the command [s] (default: %(default)s)')
    parser.add_argument('--domain-id', type=domain_id, metavar='N',
                        help="ROS_DOMAIN_ID of the replay (default: the environment's, else "
                             "the first free one on this host)")


def main(args):
    try:
        from sus.nodes.replayer import replay
    except ImportError as error:
        print(f'sus replay-test: error: needs the controller node: {error}', file=sys.stderr)
        return 2
    # It stands in for the plant: a run of its own, on a domain its node and the
    # controller's process read from the environment.
    named = os.environ.get('ROS_DOMAIN_ID')
    with run_domains(args.domain_id, 1, 'sus replay-test') as domain:
        os.environ['ROS_DOMAIN_ID'] = str(domain)
        try:
            return replay('sus replay-test', args.bag, args.controller,
                          lambda result: judge(result, args.tolerance), args.timeout)
        finally:
            if named is None:
                del os.environ['ROS_DOMAIN_ID']
            else:
                os.environ['ROS_DOMAIN_ID'] = named


def judge(result, tolerance_A):
    """Print the comparison; 0 if no current differs by more than ``tolerance_A``, else 1,
    as for a replay cut short."""
    print(result.table())
    if result.cut_short:
        print(f'FAILED: {result.cut_short}')
        return 1
    worst = result.max_abs_A()
    if worst > tolerance_A:
        print(f'FAILED: max current difference {worst:.3g} A > {tolerance_A:g} A')
        return 1
    print(f'passed: max current difference {worst:.3g} A <= {tolerance_A:g} A')
    return 0
