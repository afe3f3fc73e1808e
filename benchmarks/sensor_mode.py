"""How much of their CG rms reduction the skyhook laws keep on sensors, and what costs it.

For each of the paper's scenarios and each skyhook law, prints the rms vertical acceleration
at CG with the passive law, with the law on the truth, and with the law on the sensors
(sus.simulation.simulate_on_sensors) of config/sensors.yaml, of those sensors without
delay, and of ideal sensors (the estimator alone); "kept" is the share of the reduction
against passive that remains.
Usage: python benchmarks/sensor_mode.py [--seed N]
"""

import argparse
from dataclasses import replace

from sus.config import load_estimator, load_law, load_model, load_road, load_sensors
from sus.paper import DURATION_S, SCENARIOS, cg_rms
from sus.simulation import simulate, simulate_on_sensors
from sus_plant.sensors import SensorSpec, VehicleSensors

LAWS = ('onoff_skyhook', 'continuous_skyhook')


def variants(sensors, seed):
    """{label: VehicleSensors}: the configured sensors, without delay, ideal."""
    def made(specs):
        return VehicleSensors(specs, sensors.plant_rate_hz, seed)
    return {
        'sensors': made(sensors.specs),
        'no delay': made({name: replace(spec, delay_s=0.0)
                          for name, spec in sensors.specs.items()}),
        'ideal': made({name: SensorSpec(rate_hz=sensors.plant_rate_hz, noise_density=0.0,
                                        bias=0.0, quantum=0.0, delay_s=0.0)
                       for name in sensors.specs}),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seed', type=int, default=None,
                        help='noise seed (default: sensors.seed of config/sensors.yaml)')
    args = parser.parse_args()
    model, options = load_model()
    configured = load_sensors(1.0 / options['step_s'])
    seed = configured.seed if args.seed is None else args.seed
    labels = list(variants(configured, seed))
    print(f'{DURATION_S:g} s runs, rms CG vertical acceleration [m/s^2], kept [%]; '
          f'noise seed {seed}')
    print(f'{"scenario":<9}{"law":<20}{"passive":>8}{"truth":>8}'
          + ''.join(f'{label:>12}{"kept":>6}' for label in labels))
    for scenario, profile in SCENARIOS.items():
        road = load_road(profile, model.vehicle.axle_positions_m)
        passive = cg_rms(simulate(model, load_law('passive', model.damper), road, DURATION_S,
                                  **options))
        for name in LAWS:
            truth = cg_rms(simulate(model, load_law(name, model.damper), road, DURATION_S,
                                    **options))
            row = f'{scenario:<9}{name:<20}{passive:>8.3f}{truth:>8.3f}'
            for sensors in variants(configured, seed).values():
                sensed = cg_rms(simulate_on_sensors(
                    model, load_law(name, model.damper), road, DURATION_S, sensors,
                    load_estimator(options['step_s']), **options))
                row += f'{sensed:>12.3f}{100 * (passive - sensed) / (passive - truth):>6.1f}'
            print(row, flush=True)


if __name__ == '__main__':
    main()
