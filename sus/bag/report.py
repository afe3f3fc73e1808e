"""Figures and the Markdown report of an analysed bag (sus.bag.analyze)."""

from pathlib import Path

from sus.metrics import even_step, ride_metrics, weighted

#: A bag covering less than this share of its run description's duration_s is a part of it.
WHOLE_SHARE = 0.99


def metrics_by_segment(recording, **options):
    """{segment label: ride_metrics and the time it covers, ``covered_s``} of a Recording's
    segments; ``options`` are ride_metrics' keyword arguments (travel_limit_m,
    coil_resistance_ohm)."""
    return {label: {**ride_metrics(run, **options), 'covered_s': covered_s(run)}
            for label, run in recording.segments.items() if len(run.time_s) >= 2}


def covered_s(run):
    """The time the samples of ``run`` cover [s]: a step each."""
    return len(run.time_s) * even_step(run.time_s) if len(run.time_s) >= 2 else 0.0


def partial(bag, recording):
    """The line saying that ``bag`` covers clearly less than the duration_s of its run
    description, '' if it does not (or has none)."""
    duration = bag.custom.get('duration_s')
    covered = covered_s(recording.run)
    if isinstance(duration, (int, float)) and covered < WHOLE_SHARE * duration:
        return f'{bag.path}: the bag covers {covered:.3f} s of the run\'s {duration} s'
    return ''


def psd_plot(segments, path):
    """PSD of the vertical CG acceleration per segment (Welch, 4 s windows) to ``path``."""
    from scipy.signal import welch

    from sus.plots import plt, save

    figure, axis = plt.subplots(figsize=(8, 4))
    for label, run in segments.items():
        fs_hz = 1.0 / even_step(run.time_s)
        acceleration = run['body_acceleration'][:, 0]
        f_hz, psd = welch(acceleration, fs_hz, nperseg=min(len(acceleration), int(4 * fs_hz)))
        axis.loglog(f_hz[1:], psd[1:], label=label, linewidth=0.9)
    axis.set_xlabel('frequency [Hz]')
    axis.set_ylabel('PSD [(m/s$^2$)$^2$/Hz]')
    axis.set_title('Vertical acceleration at CG')
    axis.grid(True, which='both', alpha=0.3)
    axis.legend(fontsize=8)
    figure.tight_layout()
    save(figure, path)


def weighted_plot(segments, path):
    """ISO 2631-1 Wk-weighted vertical CG acceleration a_w(t) per segment to ``path``."""
    from sus.plots import plt, save

    figure, axis = plt.subplots(figsize=(8, 3.5))
    for label, run in segments.items():
        fs_hz = 1.0 / even_step(run.time_s)
        axis.plot(run.time_s, weighted(run['body_acceleration'][:, 0], fs_hz), label=label,
                  linewidth=0.8)
    axis.set_xlabel('time [s]')
    axis.set_ylabel('a$_w$ [m/s$^2$]')
    axis.set_title('ISO 2631-1 Wk-weighted vertical acceleration at CG')
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize=8)
    figure.tight_layout()
    save(figure, path)


def write_figures(recording, out, name):
    """The three PNGs of a recording in ``out``, each written whole or not at all
    (sus.plots.save); returns their paths. OSError where one cannot be written."""
    from sus import plots

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    segments = {k: v for k, v in recording.segments.items() if len(v.time_s) >= 2}
    paths = [out / f'{name}_time.png', out / f'{name}_psd.png', out / f'{name}_wk.png']
    plots.time_histories(segments, name, paths[0])
    psd_plot(segments, paths[1])
    weighted_plot(segments, paths[2])
    return paths


def metrics_table(metrics):
    """Markdown table: one row per metric, one column per segment."""
    labels = list(metrics)
    lines = ['| metric | ' + ' | '.join(labels) + ' |',
             '|---|' + '---:|' * len(labels)]
    names = next(iter(metrics.values()), {})
    for name in names:
        lines.append(f'| {name} | ' + ' | '.join(f'{metrics[label][name]:.5g}' for label in labels)
                     + ' |')
    return '\n'.join(lines)


def markdown(bag, recording, metrics, figures):
    """The report text of one bag."""
    run = recording.run
    lines = [f'# {Path(bag.path).name}', '',
             f'{len(run.time_s)} samples, {run.time_s[0]:.3f} s to {run.time_s[-1]:.3f} s; '
             f'{recording.dropped_samples} incomplete samples dropped.', '']
    part = partial(bag, recording)
    if part:
        lines += [f'**Part of the run only**: {part}.', '']
    lines += ['## Run description', '']
    for key, value in bag.custom.items():
        if isinstance(value, dict):
            lines.append(f'- **{key}**: ' + ', '.join(f'{k}={v}' for k, v in value.items()))
        else:
            lines.append(f'- **{key}**: {value}')
    lines += ['', '## Messages', '', '| topic | count |', '|---|---:|']
    lines += [f'| {topic} | {count} |' for topic, count in recording.topic_counts.items()]
    lines += ['', '## Ride metrics per controller segment', '', metrics_table(metrics), '']
    lines += [f'![{p.stem}]({p.name})' for p in figures]
    if bag.damage:
        lines += ['', '## Damage', ''] + [f'- {error}' for error in bag.damage]
    return '\n'.join(lines) + '\n'

