"""Figures like the paper's: time histories of the body and the tyre load per scenario."""

import os
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from sus_plant.model import HEAVE, PITCH, ROLL  # noqa: E402

#: (title, y label, function of a Run giving a 1-D series)
PANELS = (
    ('Vertical acceleration at CG', 'm/s$^2$', lambda run: run['body_acceleration'][:, HEAVE]),
    ('Vertical displacement at CG', 'm', lambda run: run['body_position'][:, HEAVE]),
    ('Pitch angle (nose up)', 'deg', lambda run: np.degrees(run['body_position'][:, PITCH])),
    ('Roll angle (left up)', 'deg', lambda run: np.degrees(run['body_position'][:, ROLL])),
    ('Normalised tyre force, axle 1 left', '-', lambda run: run['normalised_tyre_force'][:, 0]),
)


def time_histories(runs, title, path):
    """Write a PNG with one panel per PANELS entry, one line per run.

    Parameters
    ----------
    runs : dict
        Label -> sus.simulation.Run.
    title : str
    path : path-like
        Output file (.png).
    """
    figure, axes = plt.subplots(len(PANELS), 1, figsize=(9, 2.2 * len(PANELS)), sharex=True)
    for axis, (panel, unit, series) in zip(axes, PANELS, strict=True):
        for label, run in runs.items():
            axis.plot(run.time_s, series(run), label=label, linewidth=0.9)
        axis.set_title(panel, fontsize=10)
        axis.set_ylabel(unit)
        axis.grid(True, alpha=0.3)
    axes[0].legend(loc='upper right', fontsize=8)
    axes[-1].set_xlabel('time [s]')
    figure.suptitle(title)
    figure.tight_layout()
    save(figure, path)


def save(figure, path, dpi=110):
    """Write ``figure`` to ``path`` whole or not at all, and close it: drawn into a file
    beside it, then renamed over it, so that a full disk leaves an earlier plot as it was
    rather than cut short. OSError where it cannot be written."""
    path = Path(path)
    part = path.with_name(f'.{path.name}.part')
    try:
        figure.savefig(part, dpi=dpi, format=path.suffix.lstrip('.') or 'png')
        os.replace(part, path)
    except BaseException:
        part.unlink(missing_ok=True)
        raise
    finally:
        plt.close(figure)
