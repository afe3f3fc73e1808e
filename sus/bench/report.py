"""The bench's scorecard as JSON (for CI), Markdown and PNG plots."""

from pathlib import Path

from sus import json_text
from sus.bench.score import RIDE_ROWS, SCORE_KEYS, TIMING_ROWS


def scorecard(suite, controller, scores, outcomes, overall, budget=()):
    """The whole result as a plain dict (the JSON written to scorecard.json)."""
    scenarios = {}
    for result, outcome in zip(scores, outcomes, strict=True):
        scenarios[result.scenario] = {
            'passed': result.passed,
            'problems': result.problems,
            'thresholds_missed': result.missed,
            'values': result.values,
            'passive': {row.key: result.reference[row.key] for row in RIDE_ROWS
                        if row.key in result.reference},
            'ratio_to_passive': {row.key: result.ratio(row.key) for row in RIDE_ROWS
                                 if result.ratio(row.key) is not None},
            'bag': str(outcome.bag),
            'wall_time_s': outcome.wall_time_s,
            'duration_s': result.duration_s,
            # Set where the run ended early: its figures are not compared with passive's.
            'cut_short_at_s': result.cut_short_at_s,
        }
    return {
        'suite': suite.name, 'suite_file': str(suite.path), 'mode': suite.mode,
        'controller': controller.label,
        'passed': all(result.passed for result in scores),
        'scenarios': scenarios,
        'overall': overall,
        'budget': list(budget),
    }


def write(card, scores, outcomes, out):
    """scorecard.json, scorecard.md and the PNGs in ``out``; returns the Markdown path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'scorecard.json').write_text(json_text.dumps(card, indent=2) + '\n')
    figures = [ratio_plot(scores, out / 'ratios.png')]
    if card['budget']:
        figures.append(budget_plot(card['budget'], out / 'budget.png'))
    scenario_figures = {}
    for outcome in outcomes:
        if outcome.recording is not None:
            from sus.bag.report import write_figures

            scenario_figures[outcome.scenario] = write_figures(outcome.recording, out,
                                                               outcome.scenario)
    path = out / 'scorecard.md'
    path.write_text(markdown(card, figures, scenario_figures))
    return path


def _format(value):
    return '—' if value is None else f'{value:.4g}'


def cut_short(entry):
    """'cut short at 0.312 of 1.5 s' of a scenario's entry whose run ended early, else ''."""
    at = entry.get('cut_short_at_s')
    return '' if at is None else f'cut short at {at:.3f} of {entry["duration_s"]:g} s'


def markdown(card, figures=(), scenario_figures=None):
    """The scorecard as Markdown: verdicts, the overall table, one table per scenario."""
    verdict = 'PASSED' if card['passed'] else 'FAILED'
    lines = [f'# Bench: {card["controller"]}', '',
             f'Suite `{card["suite"]}` ({card["mode"]}): **{verdict}**. Ratios are to '
             f'passive damping on the same road; ride figures over the whole run.', '',
             '| scenario | verdict | CG rms / passive | why |', '|---|---|---:|---|']
    for name, entry in card['scenarios'].items():
        why = '; '.join(entry['problems'] + entry['thresholds_missed']) or ''
        ratio = cut_short(entry) or \
            _format(entry['ratio_to_passive'].get('cg_acceleration_rms_m_per_s2'))
        lines.append(f'| {name} | {"pass" if entry["passed"] else "FAIL"} | {ratio} | {why} |')
    lines += ['', '## Overall', '',
              'Ride rows: geometric mean of the ratio to passive; timing rows: the worst '
              'scenario. Scenarios with problems are left out.', '',
              '| figure | unit | overall |', '|---|---|---:|']
    for key, value in card['overall'].items():
        row = SCORE_KEYS[key]
        unit = '× passive' if row in RIDE_ROWS else row.unit
        lines.append(f'| {row.label} | {unit} | {_format(value)} |')
    for name, entry in card['scenarios'].items():
        short = cut_short(entry)
        short = f' The run was {short}: its ride figures are of that part of the road, not ' \
                f"compared with passive's." if short else ''
        lines += ['', f'## {name}', '', f'Bag: `{entry["bag"]}`, '
                  f'{entry["wall_time_s"]:.1f} s wall time.{short}', '',
                  '| figure | unit | value | passive | ratio |', '|---|---|---:|---:|---:|']
        for row in RIDE_ROWS + TIMING_ROWS:
            if row.key not in entry['values']:
                continue
            lines.append(f'| {row.label} | {row.unit} | {_format(entry["values"][row.key])} | '
                         f'{_format(entry["passive"].get(row.key))} | '
                         f'{_format(entry["ratio_to_passive"].get(row.key))} |')
        lines += [f'- {problem}' for problem in entry['problems'] + entry['thresholds_missed']]
        lines += [f'![{p.stem}]({p.name})' for p in (scenario_figures or {}).get(name, ())]
    if card['budget']:
        lines += ['', '## Compute budget', '', 'Real time, on the budget scenario.', '',
                  '| limit | value | CG rms / passive | commands in time [%] | '
                  'latency p99 [us] | problems |', '|---|---:|---:|---:|---:|---|']
        for point in card['budget']:
            lines.append(f'| {point["limit"]} | {point["value"]:g} | '
                         f'{_format(point["cg_ratio"])} | '
                         f'{_format(point["commands_in_time_percent"])} | '
                         f'{_format(point["latency_p99_us"])} | '
                         f'{"; ".join(point["problems"])} |')
    lines += [''] + [f'![{p.stem}]({p.name})' for p in figures]
    return '\n'.join(lines) + '\n'


def ratio_plot(scores, path):
    """Bars of CG rms and Wk rms over passive's, per scenario, to ``path``."""
    import numpy as np

    from sus.plots import plt, save

    keys = ('cg_acceleration_rms_m_per_s2', 'wk_rms_m_per_s2')
    names = [s.scenario for s in scores]
    figure, axis = plt.subplots(figsize=(max(5.0, 0.9 * len(names) + 2), 3.5))
    x = np.arange(len(names))
    for i, key in enumerate(keys):
        ratios = [s.ratio(key) if s.ratio(key) is not None else np.nan for s in scores]
        axis.bar(x + (i - 0.5) * 0.38, ratios, 0.38, label=SCORE_KEYS[key].label)
    axis.axhline(1.0, color='k', linewidth=0.8)
    axis.set_xticks(x, names, rotation=30, ha='right')
    axis.set_ylabel('ratio to passive [-]')
    axis.grid(True, axis='y', alpha=0.3)
    axis.legend(fontsize=8)
    figure.tight_layout()
    save(figure, path)
    return path


def budget_plot(points, path):
    """CG rms over passive's and commands in time against each budget limit, to ``path``."""
    from sus.plots import plt, save

    limits = list(dict.fromkeys(point['limit'] for point in points))
    figure, axes = plt.subplots(2, len(limits), figsize=(4.5 * len(limits), 5), squeeze=False)
    for column, limit in enumerate(limits):
        chosen = [p for p in points if p['limit'] == limit]
        values = [p['value'] * (1e3 if limit == 'compute_delay_s' else 1.0) for p in chosen]
        for axis, key, label in ((axes[0, column], 'cg_ratio', 'CG rms / passive [-]'),
                                 (axes[1, column], 'commands_in_time_percent',
                                  'commands in time [%]')):
            axis.plot(values, [float('nan') if p[key] is None else p[key] for p in chosen],
                      'o-')
            axis.set_ylabel(label)
            axis.grid(True, alpha=0.3)
        axes[1, column].set_xlabel('compute delay [ms]' if limit == 'compute_delay_s'
                                   else 'CPU share [-]')
        if limit == 'cpu_share':
            for axis in axes[:, column]:
                axis.invert_xaxis()
    figure.suptitle('Compute budget (real time)')
    figure.tight_layout()
    save(figure, path)
    return path
