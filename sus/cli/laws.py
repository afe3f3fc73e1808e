"""Compare every control law on the paper's three disturbances: comfort, travel, tyre load."""

from pathlib import Path

from sus import json_text

#: Start [s] of the window of the travel and tyre-load tables: past the first jolt of the sine
#: roads, which start at full velocity under every wheel (the step's axles 2-4 come later).
SETTLED_S = 2.0
#: (ride_metrics key, from time [s], heading, factor to the unit shown, format) of each table.
TABLES = (
    ('cg_acceleration_rms_m_per_s2', 0.0,
     'rms vertical acceleration at CG [m/s^2], whole run (the paper\'s metric)', 1.0, '.3f'),
    ('suspension_travel_max_m', SETTLED_S,
     f'largest |suspension deflection| [mm], from {SETTLED_S:g} s', 1000.0, '.1f'),
    ('ntf_min', SETTLED_S,
     f'least normalised tyre load [-], from {SETTLED_S:g} s (below 0 a real wheel lifts)', 1.0,
     '.3f'),
)


def add_arguments(parser):
    parser.add_argument('--json', action='store_true',
                        help='print {metric: {scenario: {law: value}}} as JSON')
    parser.add_argument('--vehicle', type=Path, action='append',
                        help='vehicle params file(s) instead of config/vehicle.yaml')
    parser.add_argument('--controllers', type=Path, action='append',
                        help='controllers params file(s) instead of config/controllers.yaml')


def main(args):
    # Imported here so that building the parser (sus --help) stays fast.
    from sus import paper
    from sus.cli.arguments import check_params_files
    from sus.metrics import ride_metrics
    from sus_controller import LAWS

    check_params_files(args.vehicle, 'vehicle', '--vehicle')
    check_params_files(args.controllers, 'controllers', '--controllers')
    runs = paper.run_paper(args.vehicle, args.controllers, laws=tuple(LAWS))
    values = {key: {scenario: {law: ride_metrics(run, start_s)[key]
                               for law, run in by_law.items()}
                    for scenario, by_law in runs.items()}
              for key, start_s, *_ in TABLES}
    print(json_text.dumps(values, indent=2) if args.json else format_tables(values))
    return 0


def format_tables(values):
    """Markdown tables, one per metric of TABLES: a row per law, a column per scenario."""
    lines = []
    for key, _, heading, factor, spec in TABLES:
        by_scenario = values[key]
        scenarios = list(by_scenario)
        lines += [heading, '', '| law | ' + ' | '.join(scenarios) + ' |',
                  '| --- |' + ' ---: |' * len(scenarios)]
        for law in next(iter(by_scenario.values())):
            cells = ' | '.join(f'{factor * by_scenario[s][law]:{spec}}' for s in scenarios)
            lines.append(f'| {law} | {cells} |')
        lines.append('')
    return '\n'.join(lines)
