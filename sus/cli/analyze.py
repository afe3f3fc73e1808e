"""Analyse a bag offline: ride metrics per controller segment, plots and a Markdown report."""

import sys
import tempfile
from pathlib import Path

from sus import json_text


def add_arguments(parser):
    parser.add_argument('bag', type=Path,
                        help='bag folder or .mcap file, or a folder of bags '
                             '(e.g. sus paper --record)')
    parser.add_argument('--out', type=Path, help='folder for the PNGs and report.md')
    parser.add_argument('--json', action='store_true', help='print the metrics as JSON')
    parser.add_argument('--allow-damaged', action='store_true',
                        help='analyse what precedes the damage of a cut or corrupt file, '
                             'the longest stretch without a gap of a run that lost steps, and '
                             'a bag holding more messages than its nodes reported publishing')


def main(args):
    from sus.bag.errors import BagError

    try:
        bags = _bags(args.bag)
        if args.out is not None:
            _check_writable(args.out)
        results = {path: analyse(path, args.out and (args.out / path.name if len(bags) > 1
                                                     else args.out), args.allow_damaged)
                   for path in bags}
    except (BagError, ValueError) as error:
        print(f'sus analyze: error: {error}', file=sys.stderr)
        return 2
    if args.json:
        print(json_text.dumps({str(p): metrics for p, (metrics, _) in results.items()}, indent=2))
    else:
        _print(results)
    return 0


def analyse(path, out=None, allow_damaged=False):
    """(metrics by segment, run description) of the bag at ``path``; report into ``out``."""
    from sus.bag import report
    from sus.bag.analyze import read_recording, run_model
    from sus.bag.errors import BagError
    from sus.bag.reader import Bag
    from sus.html import write_html

    bag = Bag(path)
    model = run_model(bag)
    _check_reported(bag, allow_damaged)
    recording = read_recording(bag, model, allow_damaged)
    for error in bag.damage:
        print(f'sus analyze: warning: {error}', file=sys.stderr)
    late = recording.plant_status and recording.plant_status.road_samples_late
    if late:
        # The plant held its last road sample (a road stopped, late): the figures are those
        # of a road other than the run description's.
        print(f'sus analyze: warning: {path}: the plant stepped on a stale road at {late} '
              f'steps (its last status): the figures include them', file=sys.stderr)
    recording, left_out = _without_gaps(path, recording, allow_damaged)
    if left_out:
        print(f'sus analyze: warning: {left_out}', file=sys.stderr)
    try:
        # As sus.metrics.vehicle_ride_metrics scores the run: a study's row, a bench's.
        metrics = report.metrics_by_segment(
            recording, travel_limit_m=model.vehicle.suspension_travel_limit_m,
            coil_resistance_ohm=model.damper.coil_resistance_ohm)
    except ValueError as error:
        raise ValueError(f'{path}: {error}') from None
    part = report.partial(bag, recording)
    if part:
        print(f'sus analyze: warning: {part}', file=sys.stderr)
    if out is not None:
        name = Path(path).name
        try:
            figures = report.write_figures(recording, out, name)
            page = out / f'{name}.md'
            text = report.markdown(bag, recording, metrics, figures)
            if left_out:
                text += f'\n**Longest stretch without a gap only**: {left_out}.\n'
            page.write_text(text)
            print(f'wrote {page} and {write_html(page)}')
        except OSError as error:   # a name too long, a full disk: said in one line
            raise BagError(f'--out: cannot write {error.filename or out}: '
                           f'{error.strerror or error}') from None
    return metrics, bag.custom


def _check_reported(bag, allow_damaged):
    """BagError if ``bag`` holds more messages of a topic than its nodes reported publishing
    (sus.bag.published): a publisher that sent no report wrote there, and which samples are
    the run's is not known; with ``allow_damaged`` a warning. Its damage is left to the
    reading that follows. A warning for each parameter set while the run ran: the
    description, in the report, gives the value it started with."""
    from sus.bag.errors import BagError
    from sus.bag.published import DistrustedReports, check, extra_clause

    try:
        checked = check(bag)
    except DistrustedReports as error:
        checked = error.check
        said = extra_clause(error.check)
        if said and not allow_damaged:
            raise BagError(f'{bag.path}: {said}: which samples are the run\'s is not known; '
                           f'--allow-damaged analyses them all') from None
        if said:
            print(f'sus analyze: warning: {bag.path}: {said}: analysed them all',
                  file=sys.stderr)
    for said in checked.set_at_run_time:
        print(f'sus analyze: warning: {bag.path}: {said} (the run description gives the value '
              f'it started with)', file=sys.stderr)


def _without_gaps(path, recording, allow_damaged):
    """(``recording``, ''), or where it lost steps (its longest stretch without a gap, the
    line saying what it leaves out) with ``allow_damaged``, a ValueError saying where the
    first gap is without."""
    from sus.bag.analyze import describe_gaps, gaps, longest_stretch

    found = gaps(recording.run.time_s)
    if not found:
        return recording, ''
    kept = longest_stretch(recording)
    span = f'{kept.run.time_s[0]:.3f} s to {kept.run.time_s[-1]:.3f} s'
    if not allow_damaged:
        raise ValueError(f'{path}: the bag has {describe_gaps(found)}; --allow-damaged '
                         f'analyses the longest stretch without one, {span}')
    left_out = ' and '.join(f'{begin:.3f} s to {end:.3f} s' for begin, end in kept.left_out)
    return kept, (f'{path}: the bag has {describe_gaps(found)}: analysed the longest '
                  f'stretch without one, {span}; left out {left_out}')


def _check_writable(out):
    """BagError unless the report can be written into ``out``: said before the analysis,
    not after it."""
    from sus.bag.errors import BagError

    try:
        out.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=out).close()
    except OSError as error:
        raise BagError(f'{out}: cannot write the report there: {error.strerror}') from None


def _bags(path):
    """``path`` if it is a bag, else the bags directly under it."""
    if path.is_file() or any(path.glob('*.mcap')):
        return [path]
    bags = _bags_under(path)
    if not bags:
        raise ValueError(f'{path}: neither a bag nor a folder of bags')
    return bags


def _bags_under(path):
    return sorted(p for p in Path(path).iterdir() if p.is_dir() and any(p.glob('*.mcap'))) \
        if Path(path).is_dir() else []


def _print(results):
    from sus.bag.report import metrics_table
    from sus.cli.paper import format_table
    from sus.paper import LAWS, SCENARIOS

    found = {}
    for path, (metrics, custom) in results.items():
        print(f'{path}')
        print(metrics_table(metrics))
        law = custom.get('law')
        if law in metrics:
            found[custom.get('scenario'), law] = metrics[law]['cg_acceleration_rms_m_per_s2']
    # The paper's table, in its order, when the bags are the paper's runs (sus paper --record).
    paper = {scenario: {law: found[scenario, law] for law in LAWS if (scenario, law) in found}
             for scenario in SCENARIOS}
    paper = {scenario: by_law for scenario, by_law in paper.items() if by_law}
    if paper:
        print(format_table(paper))
