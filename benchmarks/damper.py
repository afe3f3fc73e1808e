"""Figures of the Bouc-Wen damper: integrator error per substeps, and what the coil lag costs.

Prints (1) the max error in CG vertical acceleration against the DOP853 reference
(sus.reference.sampled_data, the step with the run's currents replayed open loop) for 2, 4,
8 substeps, and (2) the CG rms of each law on the roll mode with the Bingham damper (1 ms)
and the Bouc-Wen damper at several coil lags. docs/model.md gives the figures.
Usage: python benchmarks/damper.py [--duration S] [--skip-accuracy]
"""

import argparse
from dataclasses import replace

import numpy as np

from sus.config import default_files, load_law, load_model, load_road
from sus.paper import cg_rms
from sus.reference import Replay, sampled_data
from sus.simulation import simulate
from sus_plant import VehicleModel
from sus_plant.model import HEAVE

LAWS = ('passive', 'onoff_skyhook', 'continuous_skyhook')
SUBSTEPS = (2, 4, 8)
COIL_LAGS_S = (1e-4, 0.010, 0.015, 0.020)


def accuracy(model, duration_s):
    print(f'max |CG vertical acceleration error| [m/s^2], {duration_s:g} s, substeps '
          + ' '.join(f'{n:>8}' for n in SUBSTEPS))
    for road_name in ('pitch_mode', 'roll_mode', 'step'):
        road = load_road(road_name, model.vehicle.axle_positions_m)
        for name in LAWS:
            errors = []
            for substeps in SUBSTEPS:
                run = simulate(model, load_law(name, model.damper), road, duration_s,
                               substeps=substeps)
                # On the steps the laws decide at near-zero rates: replay, see docs/model.md.
                law = Replay(run) if road_name == 'step' else load_law(name, model.damper)
                reference = sampled_data(model, law, road, duration_s)
                errors.append(np.abs(run['body_acceleration'][:, HEAVE]
                                     - reference['body_acceleration'][:, HEAVE]).max())
            print(f'{road_name:<11} {name:<19}' + ' '.join(f'{e:8.1e}' for e in errors),
                  flush=True)


def coil_lag_cost(bingham, bingham_options, bouc_wen, options, duration_s):
    road = load_road('roll_mode', bingham.vehicle.axle_positions_m)
    print(f'\nCG rms [m/s^2], roll mode, {duration_s:g} s: Bingham 1 ms, then Bouc-Wen with '
          'coil lags ' + ', '.join(f'{1e3 * lag:g} ms' for lag in COIL_LAGS_S))
    for name in LAWS:
        ideal = cg_rms(simulate(bingham, load_law(name, bingham.damper), road, duration_s,
                                **bingham_options))
        row = [f'{ideal:.3f}']
        for lag in COIL_LAGS_S:
            model = VehicleModel(bouc_wen.vehicle,
                                 replace(bouc_wen.damper, coil_time_constant_s=lag))
            value = cg_rms(simulate(model, load_law(name, model.damper), road, duration_s,
                                    **options))
            row.append(f'{value:.3f} ({100 * (value / ideal - 1):+.1f} %)')
        print(f'{name:<19} ' + '  '.join(row), flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=10.0, help='simulated time [s]')
    parser.add_argument('--skip-accuracy', action='store_true',
                        help='only the coil-lag table (the references take minutes)')
    args = parser.parse_args()
    bouc_wen, options = load_model(default_files('vehicle', 'bouc_wen'))
    if not args.skip_accuracy:
        accuracy(bouc_wen, args.duration)
    coil_lag_cost(*load_model(), bouc_wen, options, args.duration)


if __name__ == '__main__':
    main()
