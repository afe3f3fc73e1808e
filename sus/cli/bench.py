"""Bench a controller: run a suite of scenarios on the plant, score it against passive.

The controller is a command line of the user's (--controller "ros2 run my_pkg my_ctrl",
run with the bench's ROS environment) or one of the project's laws (--law). Every scenario
is recorded to a bag; the scorecard goes to OUT/scorecard.{md,json} with PNG plots. OUT is
a new or empty folder, or an earlier bench's, which it replaces as a whole. Exit status 1
when a scenario fails or misses a threshold of the suite, 2 on a usage error.
"""

import sys
from pathlib import Path

from sus import json_text
from sus.cli.arguments import domain_id, run_domains
from sus_controller import LAWS

BAR_WIDTH = 30


def add_arguments(parser):
    who = parser.add_mutually_exclusive_group(required=True)
    who.add_argument('--controller', metavar='COMMAND',
                     help='command that starts the controller under test, e.g. '
                          '"ros2 run my_pkg my_ctrl"')
    who.add_argument('--law', choices=sorted(LAWS), help="the project's controller node "
                                                         'running this law')
    parser.add_argument('--suite', default='default', metavar='NAME|FILE',
                        help='suite name in config/suites/ or a YAML file (default: '
                             '%(default)s)')
    parser.add_argument('--out', type=Path, metavar='DIR',
                        help='folder for bags and the scorecard: a new or empty one, or an '
                             "earlier sus bench's, which it replaces (default: "
                             'out/bench/<name>)')
    parser.add_argument('--domain-id', type=domain_id, metavar='N',
                        help="ROS_DOMAIN_ID of the runs (default: the environment's, else the "
                             "first free one on this host)")
    parser.add_argument('--no-budget', action='store_true',
                        help="skip the suite's compute-budget sweep")
    parser.add_argument('--json', action='store_true', help='print the scorecard as JSON')
    parser.add_argument('--quiet', action='store_true', help='no progress bar')


def main(args):
    from sus.bench import report
    from sus.bench.bench import run_budget, run_suite
    from sus.bench.folder import check_out, replace_out
    from sus.bench.run import Controller
    from sus.bench.suite import load_suite

    suite = load_suite(args.suite)
    if args.law:
        controller = Controller.from_law(args.law)
    else:
        try:
            controller = Controller.from_command(args.controller)
        except ValueError as error:
            print(f'sus bench: error: --controller: {error}', file=sys.stderr)
            return 2
    out = args.out or Path('out') / 'bench' / _slug(args.law or controller.command[-1])
    check_out(out)
    bar = ProgressBar(enabled=not args.quiet)
    try:
        with run_domains(args.domain_id, 1, 'sus bench') as domain_id:
            # Once the domain is the bench's: a bench refused it keeps the earlier output.
            replace_out(out)
            scores, outcomes, overall = run_suite(suite, controller, out, domain_id, bar.show)
            budget = []
            if suite.budget is not None and not args.no_budget:
                budget = run_budget(suite, controller, out, domain_id, bar.show,
                                    log=lambda text: print(text, file=sys.stderr))
    finally:
        bar.close()
    card = report.scorecard(suite, controller, scores, outcomes, overall, budget)
    path = report.write(card, scores, outcomes, out)
    if args.json:
        print(json_text.dumps(card, indent=2))
    else:
        for name, entry in card['scenarios'].items():
            print(summary_line(name, entry))
        print(f'{"PASSED" if card["passed"] else "FAILED"}: scorecard in {path}')
    return 0 if card['passed'] else 1


def summary_line(name, entry):
    """``name: pass, CG rms 0.812 x passive``, with why it failed: scenario ``name`` of the
    scorecard (its ``entry``) in one line."""
    from sus.bench.report import cut_short

    why = '; '.join(entry['problems'] + entry['thresholds_missed'])
    ratio = entry['ratio_to_passive'].get('cg_acceleration_rms_m_per_s2')
    # A run cut short covered part of the road: nothing to compare with passive's.
    figure = cut_short(entry) or (f'CG rms {ratio:.3f} x passive' if ratio is not None else '')
    return (f'{name}: {"pass" if entry["passed"] else "FAIL"}'
            f'{f", {figure}" if figure else ""}{f" ({why})" if why else ""}')


def _slug(text):
    return ''.join(c if c.isalnum() or c in '-_' else '_' for c in Path(text).name)


class ProgressBar:
    """One line on stderr: the run's index, its scenario, and its simulated time."""

    def __init__(self, enabled=True, stream=sys.stderr):
        self.enabled = enabled
        self.stream = stream
        self.tty = stream.isatty()
        self.last = None

    def show(self, index, count, scenario, sim_time_s):
        if not self.enabled:
            return
        fraction = min(sim_time_s / scenario.duration_s, 1.0)
        filled = int(round(fraction * BAR_WIDTH))
        line = (f'[{index + 1}/{count}] {scenario.name:<14} '
                f'|{"#" * filled}{"." * (BAR_WIDTH - filled)}| '
                f'{sim_time_s:6.2f}/{scenario.duration_s:g} s')
        if self.tty:
            self.stream.write('\r' + line)
            self.stream.flush()
        elif (index, scenario.name) != self.last:
            self.stream.write(f'[{index + 1}/{count}] {scenario.name}\n')
        self.last = (index, scenario.name)

    def close(self):
        if self.enabled and self.tty and self.last is not None:
            self.stream.write('\n')
