"""Run a design study (grid, ranges, draws) offline or on the node set: table, plots, summary."""

import argparse
import os
import signal
import sys
import time
from contextlib import nullcontext
from pathlib import Path

from sus.cli.arguments import domain_id, environment_domain_id, run_domains
from sus.domain import MAX_DOMAIN_ID


def add_arguments(parser):
    parser.add_argument('study', help='study file, or a name in config/studies/ '
                                      '(skyhook_gain, ride_limited_speed)')
    parser.add_argument('--out', type=Path,
                        help='folder for the results (default: sweep_<study name>); a study '
                             'stopped half way goes on from what it holds')
    parser.add_argument('--workers', type=int, default=1,
                        help='local worker processes (default: %(default)s)')
    parser.add_argument('--scheduler', metavar='ADDRESS',
                        help='run on the dask.distributed cluster of this scheduler '
                             '(tcp://host:8786) instead of local processes')
    parser.add_argument('--domain-id', type=domain_id, metavar='N',
                        help="first ROS_DOMAIN_ID of a study of the node set (mode lockstep "
                             "or realtime): one a worker, N on (default: the environment's, "
                             "else the first free ones on this host)")
    parser.add_argument('--quiet', action='store_true', help='no progress line')


class Progress:
    """``done/total runs``, the share and the time left, on one line of ``stream``: rewritten
    in place on a terminal, else printed at most every ``every_s``."""

    def __init__(self, stream=sys.stderr, every_s=10.0):
        self.stream = stream
        self.every_s = every_s
        self.start = time.monotonic()
        self.first_done = None
        self.printed = -every_s

    def __call__(self, done, total):
        now = time.monotonic() - self.start
        if self.first_done is None:
            self.first_done = done   # runs already on disk take no time
        ran = done - self.first_done
        left = f', about {_clock(now / ran * (total - done))} left' if 0 < ran < total - \
            self.first_done else ''
        line = f'sus sweep: {done}/{total} runs ({100 * done / max(total, 1):.0f} %), ' \
               f'{_clock(now)}{left}'
        if self.stream.isatty():
            print(f'\r{line}', end='\n' if done == total else '', file=self.stream, flush=True)
        elif done == total or now - self.printed >= self.every_s:
            print(line, file=self.stream, flush=True)
            self.printed = now


def _first_domain(args):
    """The ROS domain its user names for the first worker of a study of the node set; None
    where none is named."""
    from sus.config import ConfigError

    if args.domain_id is not None:
        first, named = args.domain_id, f'--domain-id {args.domain_id}'
    elif os.environ.get('ROS_DOMAIN_ID'):
        try:
            first = environment_domain_id()
        except argparse.ArgumentTypeError as error:
            raise ConfigError(str(error)) from None
        named = f'ROS_DOMAIN_ID {first}'
    else:
        return None
    if first + args.workers - 1 > MAX_DOMAIN_ID:
        raise ConfigError(f'{named} with --workers {args.workers}: the domains '
                          f'{first}-{first + args.workers - 1} go past {MAX_DOMAIN_ID}, the '
                          f'last ROS domain id')
    return first


def _check_run_length(study):
    """Refuse runs of more steps than ``sus simulate`` makes (sus.simulation.MAX_STEPS):
    each keeps every step in memory. The longest in steps is named: its time at its
    plant.rate_hz (an axis may vary the rate)."""
    from sus.config import ConfigError
    from sus.simulation import too_long

    runs = _run_lengths(study)
    if not runs:
        return
    seconds, rate_hz, key = max(runs, key=lambda run: (run[0] * run[1], run))
    problem = too_long(seconds, 1.0 / rate_hz)
    if problem:
        raise ConfigError(f'{study.path}: {key}: runs of {problem}')


def _run_lengths(study):
    """{(simulated time [s], plant.rate_hz [Hz], the key that sets the time)} of the study's
    runs: a grid's ``duration_s``, a ride-limited-speed search's run at its lowest speed. A
    rate that is no number > 0 is left out: building the vehicle refuses it."""
    from sus.study.run import case_params, speed_run_s

    base_rate_hz = study.base['plant.rate_hz'][0]

    def rate_of(case):
        rate_hz = case.values.get('plant.rate_hz', base_rate_hz)
        is_rate = isinstance(rate_hz, (int, float)) and not isinstance(rate_hz, bool) \
            and rate_hz > 0
        return rate_hz if is_rate else None

    if study.speed is None:
        rates = {rate_of(case) for case in study.cases} - {None}
        return {(study.duration_s, rate_hz, 'duration_s') for rate_hz in rates}
    low = study.speed.speeds_m_per_s[0]
    return {(speed_run_s(study, case, case_params(study, case), low), rate_of(case),
             'distance_m' if case.road == 'iso8608' else 'speeds_m_per_s')
            for case in study.cases if rate_of(case) is not None}


def _clock(seconds):
    minutes, seconds = divmod(int(seconds), 60)
    return f'{minutes // 60}:{minutes % 60:02d}:{seconds:02d}'


def main(args):
    from sus.config import ConfigError
    from sus.study.report import write_report
    from sus.study.run import Stopped, run_study
    from sus.study.spec import load_study

    cores = os.cpu_count() or 1
    if not 1 <= args.workers <= cores:
        raise ConfigError(f'--workers must be 1 to {cores} (the cores of this machine: more '
                          f'would only share them), got {args.workers}')
    study = load_study(args.study)
    _check_run_length(study)
    # A SIGTERM stops a study as Ctrl-C does: the runs under way stopped, the chunks that
    # ended kept.
    terminated = []

    def terminate(number, frame):
        terminated.append(number)
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, terminate)
    domains = nullcontext()
    if study.mode != 'offline':
        domains = run_domains(_first_domain(args), args.workers, 'sus sweep')
    out = args.out or Path(f'sweep_{study.path.stem}')
    print(f'{study.path}: {study.kind}, {len(study.cases)} runs ({study.mode})', file=sys.stderr)
    start = time.monotonic()
    with domains as first:
        nodes = {}
        if first is not None:
            from sus.bench.study import run_on_nodes
            nodes = {'run_on_nodes': run_on_nodes, 'domain_id': first}
        try:
            rows = run_study(study, out, args.workers, args.scheduler,
                             None if args.quiet else Progress(), **nodes)
        except Stopped as stopped:
            return _stopped(f'{stopped.kept} of {stopped.total} runs are kept in {out}: the '
                            f'same command goes on from them', terminated)
        except KeyboardInterrupt:
            return _stopped('nothing was run', terminated)
    try:
        for path in write_report(study, rows, out, time.monotonic() - start):
            print(f'wrote {path}')
    except KeyboardInterrupt:
        return _stopped(f'while writing the report; every run is kept in {out}: the same '
                        f'command writes it', terminated)
    failed = sum(1 for row in rows if row.get('problems'))
    if failed:
        print(f'sus sweep: {failed} of {len(rows)} runs failed ({out / "summary.md"}, "Runs '
              f'that failed")', file=sys.stderr)
    return 1 if rows and failed == len(rows) else 0


def _stopped(what, terminated):
    """Say, on a line of its own, what a stopped sweep leaves; its exit status, as a shell
    gives a process a signal ended: 128 + SIGTERM if ``terminated``, else 128 + SIGINT."""
    if sys.stderr.isatty():
        print(file=sys.stderr)   # after a progress line, not on it
    print(f'sus sweep: stopped; {what}', file=sys.stderr)
    return 128 + (signal.SIGTERM if terminated else signal.SIGINT)
