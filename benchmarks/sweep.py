"""Wall time of design studies through ``sus sweep``'s machinery: a grid study of N runs and
a ride-limited-speed study, each on 1 and on ``--workers`` processes.

Prints for each: runs, wall time, runs per second, simulated vehicle-seconds per second of
wall time and per core, and checks that the tables of both worker counts are the same.
Usage: python benchmarks/sweep.py [--runs N] [--duration S] [--workers N] [--skip-speed]
"""

import argparse
import math
import tempfile
import time
from pathlib import Path

import yaml

from sus.study.report import write_table
from sus.study.run import run_study
from sus.study.spec import load_study

LAWS = ['passive', 'onoff_skyhook', 'continuous_skyhook', 'groundhook']
CLASSES = ['B', 'C', 'D', 'E']
SPEEDS = [5.0, 10.0, 15.0, 20.0, 25.0]
ALL_LAWS = ['passive', 'onoff_skyhook', 'continuous_skyhook', 'groundhook', 'hybrid', 'add',
            'sh_add', 'lqr']


def grid_study(runs, duration_s):
    """A study of about ``runs`` runs: the laws x ISO B-E x 5 speeds x road seeds."""
    seeds = max(1, math.ceil(runs / (len(LAWS) * len(CLASSES) * len(SPEEDS))))
    return {'kind': 'grid', 'laws': LAWS, 'roads': ['iso8608'], 'duration_s': duration_s,
            'axes': {'iso8608.road_class': CLASSES, 'iso8608.speed_m_per_s': SPEEDS,
                     'iso8608.seed': list(range(1, seeds + 1))}}


def speed_study():
    return {'kind': 'ride_limited_speed', 'laws': ALL_LAWS, 'road_classes': ['E', 'F', 'G', 'H'],
            'speeds_m_per_s': [1.0, 30.0], 'tolerance_m_per_s': 0.1, 'distance_m': 200.0}


def timed(document, folder, workers):
    path = folder / 'study.yaml'
    path.write_text(yaml.safe_dump(document))
    study = load_study(str(path))
    out = folder / f'out{workers}'
    start = time.perf_counter()
    rows = run_study(study, out, workers)
    wall = time.perf_counter() - start
    write_table(study, rows, out)
    return study, rows, wall, (out / 'results.csv').read_text()


def report(name, document, workers):
    with tempfile.TemporaryDirectory() as folder:
        tables = []
        for count in sorted({1, workers}):
            run_folder = Path(folder) / str(count)
            run_folder.mkdir()
            study, rows, wall, table = timed(document, run_folder, count)
            tables.append(table)
            if study.speed is None:
                simulated = len(rows) * study.duration_s
                figures = f'{simulated / wall:8.0f} veh-s/s, {simulated / wall / count:7.0f} ' \
                          f'per core'
            else:
                figures = f'{sum(row["runs"] for row in rows)} runs in all'
            print(f'{name:<20} {count} worker(s): {len(rows):6d} cases, {wall:7.1f} s, '
                  f'{len(rows) / wall:7.1f} cases/s, {figures}')
        print(f'{name:<20} same table on 1 and {workers} workers: {tables[0] == tables[-1]}')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=400, help='runs of the grid study')
    parser.add_argument('--duration', type=float, default=10.0, help='simulated time a run [s]')
    parser.add_argument('--workers', type=int, default=2, help='processes besides one')
    parser.add_argument('--skip-speed', action='store_true',
                        help='leave out the ride-limited-speed study')
    args = parser.parse_args()
    report('grid', grid_study(args.runs, args.duration), args.workers)
    if not args.skip_speed:
        report('ride-limited speed', speed_study(), args.workers)


if __name__ == '__main__':
    main()
