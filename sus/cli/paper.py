"""Reproduce the paper's table: 3 disturbances x 3 laws, rms CG acceleration, with plots."""

import sys
from pathlib import Path

from sus import json_text
from sus.cli.arguments import check_params_files, domain_id
from sus.paper import LAWS, PAPER_RMS_M_PER_S2, SCENARIOS, case_name

REPORT_TITLE = '# sus paper: passive, on-off and continuous skyhook on the paper\'s disturbances'
#: What sus paper writes in its --out: an --out holding anything else is not its own.
OUT_NAMES = {'report.md', 'report.html', 'bags', *(f'{scenario}.png' for scenario in SCENARIOS)}


def add_arguments(parser):
    parser.add_argument('--out', type=Path, default=Path('out/paper'),
                        help='folder for the plots, the report and the bags: a new or empty '
                             'one, or an earlier sus paper\'s (default: %(default)s)')
    parser.add_argument('--json', action='store_true',
                        help='print only the 9 rms values as JSON')
    parser.add_argument('--nodes', action='store_true',
                        help='also run every case through the ROS nodes over DDS in lockstep, '
                             'recorded to OUT/bags, and compare with the offline runs')
    parser.add_argument('--domain-id', type=domain_id, metavar='N',
                        help='ROS_DOMAIN_ID for --nodes (default: the environment\'s)')
    parser.add_argument('--vehicle', type=Path, action='append',
                        help='vehicle params file(s) instead of config/vehicle.yaml')
    parser.add_argument('--controllers', type=Path, action='append',
                        help='controllers params file(s) instead of config/controllers.yaml')
    parser.add_argument('--record', type=Path, metavar='DIR',
                        help='write each offline run as a bag DIR/<scenario>_<law> '
                             '(sus analyze DIR)')


def main(args):
    # Imported here so that building the parser (sus --help) stays fast.
    from sus import paper, plots
    from sus.html import write_html

    check_params_files(args.vehicle, 'vehicle', '--vehicle')
    check_params_files(args.controllers, 'controllers', '--controllers')
    check_outputs(args)
    runs = paper.run_paper(args.vehicle, args.controllers)
    computed = paper.comparison(runs)
    nodes = difference = None
    if args.nodes:
        node_runs = paper.run_paper_nodes(args.out / 'bags', args.domain_id, args.vehicle,
                                          args.controllers)
        nodes = paper.comparison(node_runs)
        difference = paper.largest_difference(node_runs, runs)
    if args.json:
        if args.record:   # what it wrote on stderr: stdout is the JSON
            record(runs, args.record, args.vehicle, args.controllers, sys.stderr)
        print(json_text.dumps(nodes or computed, indent=2))
        return 0
    table = format_table(computed, nodes)
    print(table)
    if nodes is not None:
        print(f'largest difference, nodes against offline, over every output: {difference:.3g}')
    if args.record:
        record(runs, args.record, args.vehicle, args.controllers)
    figures = []
    report = args.out / 'report.md'
    try:
        for scenario, by_law in runs.items():
            path = args.out / f'{scenario}.png'
            plots.time_histories(by_law, f'{scenario} disturbance', path)
            figures.append(path.name)
            print(f'wrote {path}')
        report.write_text(report_markdown(table, difference, figures, args.nodes))
        print(f'wrote {report} and {write_html(report)}')
    except OSError as error:
        from sus.config import ConfigError

        raise ConfigError(f'--out: cannot write {error.filename or args.out}: '
                          f'{error.strerror or error}') from None
    return 0 if difference is None or difference < 1e-9 else 1


def check_outputs(args):
    """Refuse, before any run, what paper could not write at its end, or would overwrite
    of someone else's: an --out holding files sus paper did not write (it writes into a new
    or empty folder, or over its own report and plots), bags of --nodes (in OUT/bags) or of
    --record that are there already. Makes the folders."""
    from sus.config import ConfigError

    if args.nodes or not args.json:
        if args.record and args.record.resolve().is_relative_to(args.out.resolve()):
            # Its bags would be what the next sus paper into --out refuses as not its own.
            raise ConfigError(f'--record: {args.record} is in --out {args.out}: give a folder '
                              f'of its own (--nodes records into {args.out / "bags"})')
        _check_out(args.out)
        _make_folder(args.out, '--out')
    if args.record and args.record.is_dir() and any(args.record.iterdir()):
        # Its bags beside what is there: inside another bag, say.
        held = min(path.name for path in args.record.iterdir())
        raise ConfigError(f'--record: {args.record}: holds {held}: give a new or empty folder')
    bags = [(args.out / 'bags', '--out')] if args.nodes else []
    bags += [(args.record, '--record')] if args.record else []
    for folder, option in bags:
        _make_folder(folder, option)
        for scenario in SCENARIOS:
            for law in LAWS:
                bag = folder / case_name(scenario, law)
                if bag.exists() and (not bag.is_dir() or any(bag.iterdir())):
                    raise ConfigError(f'{option}: {bag}: exists already and is not an empty '
                                      f'folder')


def _check_out(out):
    """Refuse an --out ``out`` that holds what sus paper did not write: anything else than
    OUT_NAMES, or no report of its own beside them."""
    from sus.config import ConfigError

    names = sorted(path.name for path in out.iterdir()) if out.is_dir() else []
    if not names:
        return   # new or empty (a file there, _make_folder says)
    others = [name for name in names if name not in OUT_NAMES]
    if others:
        problem = f'holds {others[0]}, which sus paper does not write'
    elif 'report.md' not in names:
        problem = f'holds {names[0]} but no report of sus paper'
    elif not _is_report(out / 'report.md'):
        problem = 'its report.md is not one of sus paper'
    else:
        return
    raise ConfigError(f'--out: {out}: {problem}: give a new or empty folder, or one of an '
                      f'earlier sus paper (whose report and plots it replaces)')


def _is_report(path):
    """Whether ``path`` is a report of sus paper (report_markdown)."""
    try:
        with open(path, encoding='utf-8') as report:
            return report.readline() == REPORT_TITLE + '\n'
    except (OSError, UnicodeDecodeError):
        return False


def _make_folder(folder, option):
    from sus.config import ConfigError

    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(f'{option}: {folder}: cannot make the folder: '
                          f'{error.strerror}') from None


def format_table(computed, nodes=None):
    """The paper's Table II beside the computed values, with the relative difference.

    With ``nodes`` (the same layout, from the runs through the ROS nodes) a column more.
    """
    nodes_header = f' {"nodes":>7}' if nodes else ''
    lines = ['rms vertical acceleration at CG [m/s^2], 10 s runs',
             f'{"scenario":<8} {"law":<20} {"paper":>7} {"sus":>7}{nodes_header} {"diff":>8}']
    for scenario, by_law in computed.items():
        for law, value in by_law.items():
            reference = PAPER_RMS_M_PER_S2[scenario][law]
            through_nodes = f' {nodes[scenario][law]:7.3f}' if nodes else ''
            lines.append(f'{scenario:<8} {law:<20} {reference:7.2f} {value:7.3f}{through_nodes} '
                         f'{(value - reference) / reference:+8.1%}')
    return '\n'.join(lines)


def report_markdown(table, difference, figures, through_nodes):
    """The report of a paper run: the table, how the nodes agreed, the figures."""
    lines = [REPORT_TITLE, '', '```', table, '```', '']
    if through_nodes:
        lines += [f'Every case also ran through the road, plant and controller nodes over DDS in '
                  f'lockstep, recorded to `bags/`; the largest difference from the offline run '
                  f'over every output is {difference:.3g} (bound: 1e-9).', '']
    lines += [f'![{name}]({name})' for name in figures]
    lines += ['', 'docs/model.md explains the model, the parameters and the differences from '
              'the paper.']
    return '\n'.join(lines) + '\n'


def record(runs, folder, vehicle_files=None, controller_files=None, stream=None):
    """Write every run of ``run_paper`` as a bag under ``folder``, saying so on ``stream``
    (default: stdout)."""
    from sus import paper
    from sus.bag.describe import describe
    from sus.bag.offline import write_run_bag

    folder.mkdir(parents=True, exist_ok=True)
    for scenario, by_law in runs.items():
        for law, run in by_law.items():
            path = folder / case_name(scenario, law)
            write_run_bag(run, path, describe(
                'offline', paper.SCENARIOS[scenario], controllers=[law],
                vehicle_files=vehicle_files, controller_files=controller_files,
                scenario=scenario, law=law, duration_s=paper.DURATION_S))
            print(f'wrote {path}', file=stream or sys.stdout)
