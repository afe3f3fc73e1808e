"""A study's results: the table (CSV, and Parquet where pyarrow is installed), its plots, and
a Markdown summary with its HTML page (docs/studies.md)."""

import csv
import math

import numpy as np

from sus.config import ConfigError
from sus.html import write_html
from sus.study.run import written_aside

#: The Pareto front's objectives, all lower-better: comfort, road holding, travel.
OBJECTIVES = ('wk_rms_m_per_s2', 'ntf_range', 'suspension_travel_max_m')
#: The metrics plotted against each numeric axis of a grid study.
PLOTTED = OBJECTIVES + ('absorbed_power_W',)
#: Grid axes whose pairs are mapped: three give three maps, more would give many.
MAPPED_AXES = 3
#: Cells of a map's panel labelled with their value; a larger grid is colour alone.
LABELLED_CELLS = 144
INPUTS = ('case', 'law', 'road', 'draw')


def columns(study, rows):
    """The table's columns: the inputs, each axis, then the metrics in their order."""
    axes = list(study.axes) + list(study.random_axes)
    names = [*INPUTS, *axes]
    for row in rows:
        names += [name for name in row if name not in names]
    return names


def write_table(study, rows, out):
    """results.csv (and results.parquet if pyarrow is there), each written aside and moved
    in: a table cut short (Ctrl-C, a full disk) never stands for the study's; the paths
    written."""
    names = columns(study, rows)
    csv_path, parquet_path = out / 'results.csv', out / 'results.parquet'
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        pyarrow = None
    # The Parquet table made first: a column it cannot type (the rows are checked, so a
    # bug) leaves neither table written, not a CSV alone.
    table = None if pyarrow is None else _arrow_table(pyarrow, names, rows, out)
    with written_aside(csv_path) as aside, aside.open('w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(names)
        for row in rows:
            writer.writerow(['' if row.get(name) is None else _text(row[name])
                             for name in names])
    if table is None:
        return [csv_path]
    with written_aside(parquet_path) as aside:
        pyarrow.parquet.write_table(table, aside)
    return [csv_path, parquet_path]


def _arrow_table(pyarrow, names, rows, out):
    """The pyarrow table of ``rows``; ConfigError naming the first column it cannot type."""
    columns = {}
    for name in names:
        try:
            columns[name] = pyarrow.array([row.get(name) for row in rows])
        except pyarrow.ArrowException as error:
            raise ConfigError(f'{out}: column {name} of the table: {error}; no table is '
                              f'written') from None
    return pyarrow.table(columns)


def _text(value):
    return repr(value) if isinstance(value, float) else str(value)


def design_axes(study):
    """The axes a design is made of: the laws' parameters and the vehicle's grid axes. The
    roads' axes and the random draws are the conditions a design is judged over."""
    return [name for name in study.axes
            if name.split('.')[0] in (*study.laws, 'vehicle', 'damper', 'plant')]


def designs(study, rows, metrics=OBJECTIVES):
    """One row per design (a law and its design axes' values) with each metric's mean over
    the conditions it ran in (roads, their axes, draws), in the order first run; nan for a
    design of which a run failed: its mean over the conditions left (the easy ones, where
    it held) put a design that diverges on the hard ones on the Pareto front."""
    names = design_axes(study)
    found = {}
    for row in rows:
        # By repr: an axis's value may be a list (vehicle.axle_positions_m), no dict key.
        key = repr([row['law'], *(row.get(name) for name in names)])
        found.setdefault(key, []).append(row)
    table = []
    for mine in found.values():
        first = mine[0]
        ran = [row for row in mine if not row.get('problems')]
        design = {'law': first['law'], **{n: first[n] for n in names
                                          if first.get(n) is not None}, 'runs': len(ran)}
        design.update({m: float(np.mean([row[m] for row in ran])) if len(ran) == len(mine)
                       else math.nan for m in metrics})
        table.append(design)
    return table


def pareto_front(rows, objectives=OBJECTIVES):
    """The rows no other row beats on every objective (all lower-better), in their order."""
    points = np.array([[row[name] for name in objectives] for row in rows], dtype=float)
    front = []
    for i, point in enumerate(points):
        if not np.isfinite(point).all():
            continue
        beaten = np.all(points <= point, axis=1) & np.any(points < point, axis=1)
        if not beaten.any():
            front.append(rows[i])
    return front


def label(design):
    """A design's name in a plot: its law and design axes' values."""
    values = [f'{name.split(".")[-1]}={_cell(value)}' for name, value in design.items()
              if '.' in name]
    return ' '.join([design['law'], *values])


def numeric_axes(study):
    """The axes with more than one numeric value: those a metric is plotted against."""
    found = [name for name, values in study.axes.items()
             if len(values) > 1 and all(isinstance(v, (int, float)) for v in values)]
    return found + list(study.random_axes)


def plot_axis(rows, axis, path, metrics=PLOTTED):
    """One panel per metric against ``axis``, a line per law and road: the median over the
    other axes and draws, their range shaded. A law the axis does not apply to (passive,
    against a skyhook gain) is a dashed line at its median on the same road."""
    from sus.plots import plt

    groups = sorted({(row['law'], row['road']) for row in rows})
    roads = {road for _, road in groups}
    x_all = sorted({row[axis] for row in rows if row.get(axis) is not None})
    figure, panels = plt.subplots(len(metrics), 1, figsize=(7, 2.3 * len(metrics)),
                                  sharex=True)
    for panel, metric in zip(panels, metrics, strict=True):
        for law, road in groups:
            mine = [row for row in rows if row['law'] == law and row['road'] == road]
            name = law if len(roads) == 1 else f'{law}, {road}'
            if all(row.get(axis) is None for row in mine):
                level = float(np.median([row[metric] for row in mine]))
                panel.plot([x_all[0], x_all[-1]], [level, level], linestyle='--', label=name)
                continue
            by_value = {}
            for row in mine:
                by_value.setdefault(row[axis], []).append(row[metric])
            x = sorted(by_value)
            values = [np.array(by_value[v], dtype=float) for v in x]
            panel.plot(x, [np.median(v) for v in values], marker='o', label=name)
            panel.fill_between(x, [v.min() for v in values], [v.max() for v in values],
                               alpha=0.15)
        panel.set_ylabel(metric, fontsize=8)
        panel.grid(True, alpha=0.3)
    panels[0].legend(fontsize=7)
    panels[-1].set_xlabel(axis)
    _save(figure, path)


def grid_axes(study):
    """The grid axes with more than one numeric value, in the study's order: the pairs of
    the first MAPPED_AXES of them are mapped."""
    return [name for name in numeric_axes(study) if name in study.axes][:MAPPED_AXES]


def metric_grid(rows, x_axis, y_axis, metric):
    """(x values, y values, medians (n_y, n_x), runs (n_y, n_x)) of ``metric`` over the rows
    that have both axes: each cell the median over the other axes and draws (NaN where a
    run diverged) and how many runs it has (0: none ran, its median NaN)."""
    mine = [row for row in rows if row.get(x_axis) is not None and row.get(y_axis) is not None]
    xs = sorted({row[x_axis] for row in mine})
    ys = sorted({row[y_axis] for row in mine})
    cells = {}
    for row in mine:
        value = row.get(metric)
        cells.setdefault((row[y_axis], row[x_axis]), []).append(
            np.nan if value is None else value)
    medians = np.array([[np.median(cells[y, x]) if (y, x) in cells else np.nan for x in xs]
                        for y in ys], dtype=float)
    runs = np.array([[len(cells.get((y, x), ())) for x in xs] for y in ys])
    return xs, ys, medians, runs


def map_groups(rows, x_axis, y_axis):
    """{(law, road): its rows} of the runs that have both axes, in law and road order: a
    map's columns."""
    groups = {}
    for row in rows:
        if row.get(x_axis) is not None and row.get(y_axis) is not None:
            groups.setdefault((row['law'], row['road']), []).append(row)
    return dict(sorted(groups.items()))


def plot_map(rows, x_axis, y_axis, path, metrics=PLOTTED):
    """Each metric over the two axes, a row of panels per metric and a column per law and
    road of ``map_groups`` (there must be one): cells at the axes' values, coloured by the
    median over the other axes and draws on one scale a metric (its finite values), each
    labelled with it on a grid of at most LABELLED_CELLS; a cell none ran is blank."""
    from sus.plots import plt

    groups = map_groups(rows, x_axis, y_axis)
    roads = {road for _, road in groups}
    figure, panels = plt.subplots(len(metrics), len(groups), squeeze=False,
                                  figsize=(1.5 + 3.5 * len(groups), 2.8 * len(metrics)),
                                  layout='constrained')
    for panel_row, metric in zip(panels, metrics, strict=True):
        grids = [metric_grid(mine, x_axis, y_axis, metric) for mine in groups.values()]
        finite = np.concatenate([values[np.isfinite(values)] for _, _, values, _ in grids])
        low, high = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
        for panel, (law, road), (xs, ys, values, runs) in zip(panel_row, groups, grids,
                                                               strict=True):
            image = panel.imshow(np.where(np.isfinite(values), values, np.nan), origin='lower',
                                 aspect='auto', vmin=low, vmax=high)
            if values.size <= LABELLED_CELLS:
                for (i, j), value in np.ndenumerate(values):
                    if runs[i, j]:
                        bright = math.isfinite(value) and high > low and \
                            (value - low) / (high - low) > 0.6
                        panel.text(j, i, f'{value:.3g}', ha='center', va='center', fontsize=6,
                                   color='black' if bright else 'white')
            panel.set_xticks(range(len(xs)), [_tick(x) for x in xs], fontsize=7)
            panel.set_yticks(range(len(ys)), [_tick(y) for y in ys], fontsize=7)
            panel.set_title(law if len(roads) == 1 else f'{law}, {road}', fontsize=8)
            panel.set_xlabel(x_axis, fontsize=7)
            panel.set_ylabel(y_axis, fontsize=7)
        figure.colorbar(image, ax=panel_row.tolist(), label=metric)
    figure.savefig(path, dpi=90)
    plt.close(figure)


def _tick(value):
    return f'{value:.10g}' if isinstance(value, float) else str(value)


def plot_pareto(table, front, path):
    """Comfort against road holding, each design a point (its means over the conditions),
    the front's designs ringed with their name and travel."""
    from sus.plots import plt

    comfort, holding, travel = OBJECTIVES
    figure, axis = plt.subplots(figsize=(7, 5))
    for law in sorted({design['law'] for design in table}):
        mine = [design for design in table if design['law'] == law]
        axis.scatter([d[comfort] for d in mine], [d[holding] for d in mine], s=18, label=law)
    axis.scatter([d[comfort] for d in front], [d[holding] for d in front], s=90,
                 facecolors='none', edgecolors='black', label='Pareto front')
    for design in front:
        axis.annotate(f'{label(design)}, {1e3 * design[travel]:.0f} mm',
                      (design[comfort], design[holding]), fontsize=7, xytext=(4, 4),
                      textcoords='offset points')
    axis.set_xlabel(f'mean {comfort} (comfort)')
    axis.set_ylabel(f'mean {holding} (road holding)')
    axis.set_title('designs, and the front over comfort, road holding and travel',
                   fontsize=10)
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize=8)
    _save(figure, path)


def plot_speeds(rows, path):
    """Ride-limited speed per law against road class (absorbed power) and bump height (peak
    acceleration); the median over the other axes and draws."""
    from sus.plots import plt

    kinds = [(road, key, label) for road, key, label in (
        ('iso8608', 'iso8608.road_class', 'ISO 8608 road class (absorbed power)'),
        ('bump', 'bump.height_m', 'bump height [m] (peak acceleration)'))
        if any(row['road'] == road for row in rows)]
    figure, panels = plt.subplots(1, len(kinds), figsize=(5.5 * len(kinds), 4), squeeze=False)
    for panel, (road, key, label) in zip(panels[0], kinds, strict=True):
        for law in sorted({row['law'] for row in rows}):
            by_value = {}
            for row in rows:
                if row['law'] == law and row['road'] == road:
                    by_value.setdefault(row[key], []).append(row['ride_limited_speed_m_per_s'])
            x = sorted(by_value)
            panel.plot([str(v) for v in x], [np.nanmedian(by_value[v]) if any(
                math.isfinite(s) for s in by_value[v]) else math.nan for v in x],
                marker='o', label=law)
        panel.set_xlabel(label)
        panel.set_ylabel('ride-limited speed [m/s]')
        panel.grid(True, alpha=0.3)
        panel.legend(fontsize=8)
    _save(figure, path)


def _save(figure, path):
    from sus.plots import plt
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)


def write_report(study, rows, out, elapsed_s):
    """The table, the plots and summary.md / summary.html in ``out``; the paths written.
    ConfigError if they cannot be written (a full disk), saying what is."""
    try:
        written = write_table(study, rows, out)
    except OSError as error:
        raise ConfigError(f'{out}: cannot write the table: {error.strerror or error}; every '
                          f'run is kept in {out / "parts"}: the same command writes it') \
            from error
    try:
        return written + _write_summary(study, rows, out, elapsed_s)
    except OSError as error:
        raise ConfigError(f'{out}: cannot write the plots and summary: '
                          f'{error.strerror or error}; the table is written '
                          f'({written[0]}), the plots are not') from error


def _write_summary(study, rows, out, elapsed_s):
    """The plots and summary.md / summary.html in ``out``; the paths written."""
    written = []
    lines = [f'# Study {study.path.stem}', '',
             f'{study.kind}: {len(rows)} runs of {", ".join(study.laws)} on '
             f'{", ".join(study.roads)}; {elapsed_s:.0f} s of wall time. Table: '
             f'[results.csv](results.csv).', '']
    # A run that failed (the bench saw it fail, the offline core refused it) has its
    # problems and no metrics.
    every_run, rows = rows, [row for row in rows if not row.get('problems')]
    failed = [row for row in every_run if row.get('problems')]
    if failed:
        lines += ['## Runs that failed', '',
                  f'{len(failed)} of {len(every_run)} runs have no metrics; the figures below '
                  f'are of the others, and a design of which a run failed has none.', '',
                  _table(study, failed, ('problems', 'bag')), '']
    if study.speed is None:
        table = designs(study, every_run)
        front = pareto_front(table)
        plot_pareto(table, front, out / 'pareto.png')
        lines += ['## Designs', '',
                  f'Each design (a law and its values of '
                  f'{", ".join(design_axes(study)) or "no axis"}) with its metrics averaged '
                  f'over the conditions it ran in (roads, their axes, draws); those on the '
                  f'Pareto front of comfort, road holding and travel (all lower-better) are '
                  f'marked.', '', '![Pareto front](pareto.png)', '',
                  _designs_table(table, front), '']
        for axis in numeric_axes(study):
            if all(row.get(axis) is None for row in rows):
                continue   # an axis of laws or roads of which no run is left
            name = f'against_{axis.replace(".", "_")}.png'
            plot_axis(rows, axis, out / name)
            lines += [f'## Against {axis}', '', f'![{axis}]({name})', '']
            written.append(out / name)
        mapped = grid_axes(study)
        for i, x_axis in enumerate(mapped):
            for y_axis in mapped[i + 1:]:
                if not map_groups(rows, x_axis, y_axis):
                    continue   # no run has both: the axes of two laws, or of two roads
                name = f'map_{x_axis.replace(".", "_")}_{y_axis.replace(".", "_")}.png'
                plot_map(rows, x_axis, y_axis, out / name)
                lines += [f'## Over {x_axis} and {y_axis}', '', f'![{x_axis}, {y_axis}]({name})',
                          '']
                written.append(out / name)
        written.append(out / 'pareto.png')
    else:
        plot_speeds(rows, out / 'speeds.png')
        written.append(out / 'speeds.png')
        lines += ['## Ride-limited speed', '', '![ride-limited speed](speeds.png)', '',
                  _table(study, rows, ('ride_limited_speed_m_per_s', 'criterion',
                                       'criterion_value', 'search')), '']
    summary = out / 'summary.md'
    summary.write_text('\n'.join(lines))
    return written + [summary, write_html(summary)]


def _table(study, rows, metrics):
    names = ['case', 'law', 'road', *[a for a in (*study.axes, *study.random_axes)
                                      if any(row.get(a) is not None for row in rows)], *metrics]
    lines = ['| ' + ' | '.join(names) + ' |', '|' + ' --- |' * len(names)]
    for row in rows:
        lines.append('| ' + ' | '.join(_cell(row.get(name)) for name in names) + ' |')
    return '\n'.join(lines)


def _designs_table(table, front):
    names = list(dict.fromkeys(name for design in table for name in design))
    names.sort(key=lambda name: (name != 'law', '.' not in name))   # law, axes, metrics
    lines = ['| ' + ' | '.join([*names, 'front']) + ' |', '|' + ' --- |' * (len(names) + 1)]
    for design in table:
        cells = [_cell(design.get(name)) for name in names]
        lines.append('| ' + ' | '.join([*cells, 'yes' if design in front else '']) + ' |')
    return '\n'.join(lines)


def _cell(value):
    if value is None:
        return ''
    return f'{value:.4g}' if isinstance(value, float) else str(value)
