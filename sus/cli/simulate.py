"""Simulate one road and one law offline and print the ride metrics, with plots."""

from pathlib import Path

from sus import json_text
from sus.cli.arguments import key_value, positive_float


def add_arguments(parser):
    parser.add_argument('--road', required=True, help='road profile (config/roads.yaml)')
    parser.add_argument('--controller', required=True, help='control law (config/controllers.yaml)')
    parser.add_argument('--duration', type=positive_float, default=10.0,
                        help='simulated time [s] (default: %(default)s)')
    parser.add_argument('--set', dest='road_params', type=key_value, action='append', default=[],
                        metavar='NAME=VALUE',
                        help='override a road parameter, e.g. speed_m_per_s=15')
    parser.add_argument('--measurement', choices=('truth', 'sensors'), default='truth',
                        help='what the law reads: the true states, or the sensors of '
                             'config/sensors.yaml through the estimator (default: %(default)s)')
    parser.add_argument('--vehicle', type=Path, action='append',
                        help='vehicle params file(s) instead of config/vehicle.yaml')
    parser.add_argument('--controllers', type=Path, action='append',
                        help='controllers params file(s) instead of config/controllers.yaml')
    parser.add_argument('--out', type=Path, help='folder for a PNG of the time histories')
    parser.add_argument('--json', action='store_true', help='print the metrics as JSON')


def main(args):
    from sus import plots
    from sus.cli.arguments import check_params_files
    from sus.config import (
        ConfigError,
        load_estimator,
        load_law,
        load_model,
        load_road,
        load_sensors,
    )
    from sus.metrics import ride_metrics
    from sus.simulation import simulate, simulate_on_sensors

    check_params_files(args.vehicle, 'vehicle', '--vehicle')
    check_params_files(args.controllers, 'controllers', '--controllers')
    model, options = load_model(args.vehicle)
    road = load_road(args.road, model.vehicle.axle_positions_m,
                     overrides=road_overrides(args.road_params), overrides_from='(--set)')
    law = load_law(args.controller, model.damper, args.controllers, vehicle=model.vehicle)
    _check_before_the_run(args, options['step_s'])
    if args.measurement == 'sensors':
        run = simulate_on_sensors(model, law, road, args.duration,
                                  load_sensors(1.0 / options['step_s']),
                                  load_estimator(options['step_s']), **options)
    else:
        run = simulate(model, law, road, args.duration, **options)
    diverged_at_s = run.diverged_at_s()
    if diverged_at_s is not None:
        raise ConfigError(f'the run diverged at t = {diverged_at_s:g} s: a step too long for '
                          f'this vehicle (raise plant.substeps or plant.rate_hz)')
    metrics = ride_metrics(run, travel_limit_m=model.vehicle.suspension_travel_limit_m)
    if args.json:
        print(json_text.dumps(metrics, indent=2))
    else:
        print(f'{args.road} / {args.controller} on {args.measurement}, {args.duration:g} s')
        for name, value in metrics.items():
            print(f'  {name:<40} {value:12.5g}')
    if args.out:
        path = args.out / f'{args.road}_{args.controller}.png'
        try:
            plots.time_histories({args.controller: run}, f'{args.road} / {args.controller}',
                                 path)
        except OSError as error:
            raise ConfigError(f'--out: cannot write {path}: {error.strerror or error}; an '
                              f'earlier one there is left as it was') from None
        print(f'wrote {path}')
    return 0


def road_overrides(pairs):
    """{name: value} of the --set ``pairs``; a name given twice is refused (the last would
    win without a word)."""
    from sus.config import ConfigError

    overrides = {}
    for name, value in pairs:
        if name in overrides:
            raise ConfigError(f'--set: {name}: given twice ({overrides[name]!r}, then '
                              f'{value!r})')
        overrides[name] = value
    return overrides


def _check_before_the_run(args, step_s):
    """Refuse what would fail in the run or after it, once the metrics are printed: a run
    shorter than one plant step of ``step_s`` [s] or of more steps than an offline run
    holds, an --out that cannot be a folder."""
    from sus.config import ConfigError
    from sus.simulation import too_long

    if args.duration < step_s:
        raise ConfigError(f'--duration: {args.duration:.12g} s is shorter than one plant step '
                          f'({step_s:g} s)')
    problem = too_long(args.duration, step_s)
    if problem:
        raise ConfigError(f'--duration: {problem}')
    if args.out:
        try:
            args.out.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise ConfigError(f'--out: {args.out}: cannot make the folder: '
                              f'{error.strerror}') from None
