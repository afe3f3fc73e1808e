"""Wall time of the fixed-step core against scipy's RK45 (the paper's ode45), per law, and
of the batch core.

For one 10 s pitch-mode run of each law, prints the wall time of ``sus.simulation.simulate``
(1 kHz, ETDRK4 with 2 substeps; the law loaded before) and, for the paper's three laws, of
``solve_ivp`` RK45 at rtol 1e-6 on the continuous-time loop (law inside the right-hand side),
and their ratio, measured in the same run (RK45 takes over a minute on the laws that switch
on the body's acceleration: every switch is a discontinuity to find); then the time a step
of one run takes in ``sus.batch.simulate_batch`` of --batch runs, metrics included, and the
simulated vehicle-seconds that makes a second of one core.
Usage: python benchmarks/core.py [--duration S] [--repeat N] [--batch N]
"""

import argparse
import statistics
import time

from sus.batch import simulate_batch
from sus.config import load_law, load_model, load_road
from sus.reference import continuous
from sus.simulation import simulate
from sus_controller.laws import LAWS

PAPER_LAWS = ('passive', 'onoff_skyhook', 'continuous_skyhook')


def wall_time(function, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=10.0, help='simulated time [s]')
    parser.add_argument('--repeat', type=int, default=3, help='runs of the core per law (median)')
    parser.add_argument('--batch', type=int, default=64, help='runs of a batch')
    args = parser.parse_args()
    model, options = load_model()
    road = load_road('pitch_mode', model.vehicle.axle_positions_m)
    print(f'{args.duration:g} s pitch-mode run; core: {1 / options["step_s"]:.0f} Hz, '
          f'{options["substeps"]} substeps; RK45 rtol 1e-6 atol 1e-9')
    print(f'{"law":<20} {"core [s]":>9} {"us/step":>8} {"RK45 [s]":>9} {"RK45 steps":>11} '
          f'{"ratio":>7}')
    for name in LAWS:
        law = load_law(name, model.damper, vehicle=model.vehicle)
        # Compile the loop for this law first: the figure is the run, not the compiler.
        simulate(model, law, road, 0.01, **options)
        core, _ = wall_time(lambda law=law: simulate(model, law, road, args.duration, **options),
                            args.repeat)
        per_step = core / (args.duration / options['step_s']) * 1e6
        line = f'{name:<20} {core:9.3f} {per_step:8.1f}'
        if name in PAPER_LAWS:
            rk45, solution = wall_time(lambda law=law: continuous(model, law, road, args.duration),
                                       1)
            line += f' {rk45:9.3f} {solution.t.size:11d} {rk45 / core:7.1f}'
        print(line)
    print(f'batch of {args.batch} runs, ISO 8608 class D roads of their own, metrics included')
    print(f'{"law":<20} {"us/step":>8} {"veh-s/s":>8}')
    for name in PAPER_LAWS:
        roads = [load_road('iso8608', model.vehicle.axle_positions_m,
                           overrides={'road_class': 'D', 'seed': seed})
                 for seed in range(1, args.batch + 1)]

        laws = [load_law(name, model.damper) for _ in roads]

        def batch(laws=laws, roads=roads, duration_s=args.duration):
            return simulate_batch([model] * len(roads), laws, roads, duration_s, **options)

        batch(duration_s=0.01)   # compiled, roads drawn
        seconds, _ = wall_time(batch, args.repeat)
        run_s = seconds / args.batch
        print(f'{name:<20} {run_s / (args.duration / options["step_s"]) * 1e6:8.2f} '
              f'{args.duration / run_s:8.0f}')


if __name__ == '__main__':
    main()
