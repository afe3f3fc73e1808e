"""Offline analysis of a bag: time histories back into Runs, ride metrics per controller.

The plant topics (sus.bag.topics) are joined on their header stamps; samples missing on
any plant topic are dropped and counted. From them the plant's state is rebuilt and every
output recomputed with the vehicle model of the run. The run is cut into segments where the
command's sender (its frame_id) changes, and sus.metrics.ride_metrics is computed for each.

A run that lost steps (a recorder short of CPU, a chunk ``sus bag repair`` dropped) has gaps
in its time, across which the metrics' filters would run at a wrong rate: ``gaps`` finds
them, and ``longest_stretch`` keeps the longest stretch without one.
"""

from dataclasses import dataclass, field

import numpy as np

from sus.bag.errors import BagError
from sus.bag.topics import (
    APPLIED,
    APPLIED_FIELDS,
    COMMAND,
    COMMAND_FIELDS,
    PLANT_TOPICS,
    arrays,
    stamp_ns,
)
from sus.metrics.ride import _STEP_RTOL
from sus.simulation import Run
from sus.topics import CLOCK_TOPIC, CORNER_NAMES, DIAGNOSTICS_TOPIC, JOINT_STATE, LoopStatus, parse
from sus_plant import N_CORNERS
from sus_plant.model import N_OUTPUTS, outputs

#: Rows gathered before they are stacked into one array (bounds the per-row overhead).
_BLOCK = 10_000
_NO_FORCE = np.full(8, np.nan)


class _Series:
    """Stamps and rows of one topic, stacked block by block."""

    def __init__(self):
        self.stamps, self.rows, self.blocks, self.labels = [], [], [], []

    def add(self, stamp, row, label=''):
        self.stamps.append(stamp)
        self.rows.append(row)
        self.labels.append(label)
        if len(self.rows) >= _BLOCK:
            self.blocks.append(np.stack(self.rows))
            self.rows = []

    def arrays(self):
        blocks = self.blocks + ([np.stack(self.rows)] if self.rows else [])
        return np.asarray(self.stamps, dtype=np.int64), (
            np.concatenate(blocks) if blocks else np.empty((0, 0)))


@dataclass
class Recording:
    """What analyze() read: segments by law, the joined Run and sample accounting."""

    run: Run
    laws: np.ndarray
    segments: dict = field(default_factory=dict)
    dropped_samples: int = 0
    topic_counts: dict = field(default_factory=dict)
    #: [(from_s, to_s)] of the samples read but not kept (longest_stretch).
    left_out: list = field(default_factory=list)
    #: The plant's last ``plant: loop`` status in the bag (sus.topics.LoopStatus), or None.
    plant_status: LoopStatus = None


@dataclass
class Gap:
    """Where a run's time steps unevenly: after the sample at ``after_s`` [s], ``step_s`` [s]
    to the next, ``lost`` steps of the run's (its median step) missing between them."""

    after_s: float
    step_s: float
    lost: int

    def __str__(self):
        if self.lost >= 1:
            return f'a gap of {self.lost} step{"s" if self.lost > 1 else ""} after ' \
                   f'{self.after_s:.3f} s'
        return f'a step of {self.step_s * 1e3:g} ms after {self.after_s:.3f} s'


def run_model(bag):
    """The vehicle model of the run in ``bag``: its metadata's parameters, else config/.

    A parameter the bag does not hold (one added to sus after the recording) comes from
    config/.
    """
    from pathlib import Path

    from sus.config import build_model, default_files, load_params

    params = load_params(default_files('vehicle'))
    vehicle = bag.custom.get('vehicle', {})
    if not isinstance(vehicle, dict):
        raise BagError(f'{bag.path}: the run description\'s vehicle is not a mapping of '
                       f'parameters but {vehicle!r}')
    source = Path(f'{bag.path} (metadata)')
    params.update({name: (value, source) for name, value in vehicle.items()})
    return build_model(params)[0]


def read_recording(bag, model, tolerate_damage=False):
    """Recording of the plant and command topics of ``bag`` (a sus.bag.reader.Bag).

    ``model`` (sus_plant.VehicleModel) is the vehicle the run was made with.
    """
    fields = {**PLANT_TOPICS, APPLIED: APPLIED_FIELDS, COMMAND: COMMAND_FIELDS}
    series = {topic: _Series() for topic in fields}
    widths = {}
    plant_status = None
    for message, decoded in bag.decoded([*series, DIAGNOSTICS_TOPIC], tolerate_damage):
        if message.topic == DIAGNOSTICS_TOPIC:
            plant_status = _newest_loop_status(decoded, plant_status)
            continue
        _check(bag, message, decoded, fields[message.topic])
        values = arrays(decoded, fields[message.topic])
        if message.topic == COMMAND and not values['force_N'].size:
            values['force_N'] = _NO_FORCE   # the force demand is optional (docs/topics.md)
        widths[message.topic] = [(f, len(v)) for f, v in values.items()]
        series[message.topic].add(stamp_ns(decoded), np.concatenate(list(values.values())),
                                  decoded.header.frame_id)
    missing = [t for t in PLANT_TOPICS if not series[t].stamps]
    if len(missing) == len(PLANT_TOPICS) and (
            plant_status or CLOCK_TOPIC in bag.topics or bag.custom.get('run_id')):
        # A run's bag (its description says so), its plant stopped before it stepped: a
        # run killed as it began, the plant waiting for its recorder.
        raise ValueError(f'{bag.path}: the plant recorded no step: its run ended before the '
                         f'first')
    if missing:
        raise ValueError(f'{bag.path}: no messages on {", ".join(missing)}; '
                         f'is this a recording of the sus plant?')
    # The plant writes no value that is no number, nor applies one (a controller's NaN is
    # refused, and its commands are what it sent): such a value is a damaged or made bag.
    for topic in (*PLANT_TOPICS, APPLIED):
        stamps, rows = series[topic].arrays()
        bad = ~np.isfinite(rows).all(axis=1) if rows.size else np.zeros(0, bool)
        if bad.any():
            raise ValueError(f'{bag.path}: {topic}: {np.count_nonzero(bad)} message(s) hold a '
                             f'value that is no finite number, the first stamped '
                             f'{stamps[bad][0] / 1e9:.3f} s: not a recording of the plant')
    recording = _join(series, widths, model)
    recording.plant_status = plant_status
    return recording


def _newest_loop_status(diagnostics, newest):
    """The newest ``plant: loop`` status of a DiagnosticArray, or ``newest`` if it has none."""
    for status in diagnostics.status:
        parsed = parse(status)
        if isinstance(parsed, LoopStatus):
            newest = parsed
    return newest


def _check(bag, message, decoded, fields):
    """ValueError unless ``decoded`` is a JointState of the 8 corners, in their order, with
    a value per corner in each field read: one value too few or too many would shift the
    others into the wrong columns."""
    if message.type != JOINT_STATE:
        raise ValueError(f'{_where(bag, message)}: is {message.type}, not {JOINT_STATE}')
    if list(decoded.name) != CORNER_NAMES:
        raise ValueError(f'{_where(bag, message)}: corner names {list(decoded.name)}, not '
                         f'{CORNER_NAMES}')
    for name, read_as in zip(('position', 'velocity', 'effort'), fields, strict=True):
        count = len(getattr(decoded, name))
        # The force demand is optional (docs/topics.md).
        if read_as is not None and count != N_CORNERS and (read_as, count) != ('force_N', 0):
            raise ValueError(f'{_where(bag, message)}: {name} has {count} values, not '
                             f'{N_CORNERS}')


def _where(bag, message):
    return f'{bag.path}: {message.topic} message at log time {message.log_time_ns} ns'


def _join(series, widths, model):
    stamps = None
    for topic in PLANT_TOPICS:
        topic_stamps = np.unique(series[topic].arrays()[0])
        stamps = topic_stamps if stamps is None else np.intersect1d(stamps, topic_stamps)
    total = max(len(np.unique(series[t].stamps)) for t in PLANT_TOPICS)
    values = {}
    for topic in PLANT_TOPICS:
        values.update(_columns(series[topic], widths[topic], stamps))
    current, labels = _at_stamps(series[APPLIED], widths.get(APPLIED), stamps,
                                 'current_A')
    force, command_labels = _at_stamps(series[COMMAND], widths.get(COMMAND),
                                       stamps, 'force_N')
    if not series[APPLIED].stamps:
        # A bag without the plant's record of what it applied: the controller's commands.
        current, labels = _at_stamps(series[COMMAND], widths.get(COMMAND), stamps,
                                     'current_A')
    # The last state has no step after it, so no applied command: it belongs to the segment
    # before it.
    for k in range(1, len(labels)):
        if not labels[k]:
            labels[k] = labels[k - 1]
    # The tyre force k_t (z_r - z_w) gives the road under each wheel.
    road = (values['wheel_position']
            + values['tyre_force'] / model.vehicle.tyre_stiffness_N_per_m)
    states = model.states_from_corners(values['corner_position'], values['corner_velocity'],
                                       values['wheel_position'], values['wheel_velocity'],
                                       values['damper_force'])
    record = np.empty((len(stamps), N_OUTPUTS))
    for k in range(len(stamps)):
        outputs(states[k], road[k], model.arrays, record[k])
    run = Run.from_record(stamps * 1e-9, road, record, current, force)
    recording = Recording(run, labels, dropped_samples=total - len(stamps),
                          topic_counts={t: len(s.stamps) for t, s in series.items()})
    recording.segments = segments(run, labels)
    return recording


def _at_stamps(topic_series, widths, stamps, name):
    """(values (n, 8) of field ``name``, frame_id labels) of a topic at ``stamps``; NaN and
    '' where the topic has no message."""
    column = np.full((len(stamps), 8), np.nan)
    labels = np.full(len(stamps), '', dtype=object)
    if not topic_series.stamps or name not in dict(widths):
        return column, labels
    topic_stamps, _ = topic_series.arrays()
    index = np.searchsorted(stamps, topic_stamps)
    hit = (index < len(stamps)) & (stamps[np.minimum(index, len(stamps) - 1)] == topic_stamps)
    column[index[hit]] = _columns(topic_series, widths)[name][hit]
    labels[index[hit]] = np.asarray(topic_series.labels, dtype=object)[hit]
    return column, labels


def _columns(topic_series, widths, stamps=None):
    """{field: (n, width) array} of a topic, at ``stamps`` (first message of each) if given."""
    topic_stamps, rows = topic_series.arrays()
    if stamps is not None:
        order = np.argsort(topic_stamps, kind='stable')
        first = order[np.unique(topic_stamps[order], return_index=True)[1]]
        rows = rows[first[np.searchsorted(topic_stamps[first], stamps)]]
    columns, start = {}, 0
    for name, width in widths:
        columns[name] = rows[:, start:start + width]
        start += width
    return columns


def stretches(time_s):
    """[(begin, end)] index ranges of the stretches of ``time_s`` that step evenly, at its
    median step as sus.metrics.even_step wants it, in order: one where it lost no step."""
    steps = np.diff(time_s)
    if not steps.size:
        return [(0, len(time_s))]
    step = np.median(steps)
    cuts = np.flatnonzero(np.abs(steps - step) > _STEP_RTOL * step) + 1
    bounds = np.r_[0, cuts, len(time_s)]
    return list(zip(bounds[:-1].tolist(), bounds[1:].tolist(), strict=True))


def gaps(time_s):
    """[Gap] between the stretches of ``time_s``, in order; [] where it steps evenly."""
    parts = stretches(time_s)
    step = np.median(np.diff(time_s)) if len(parts) > 1 else 0.0
    found = []
    for (_, end), (begin, _) in zip(parts[:-1], parts[1:], strict=True):
        gap_s = float(time_s[begin] - time_s[end - 1])
        found.append(Gap(float(time_s[end - 1]), gap_s, round(gap_s / step) - 1))
    return found


def describe_gaps(found):
    """``found`` (gaps()) in a few words: the first, and how many more there are."""
    return str(found[0]) + (f' and {len(found) - 1} more' if len(found) > 1 else '')


def longest_stretch(recording):
    """The Recording of the longest stretch of ``recording`` that steps evenly (the first
    of equal ones), its ``left_out`` saying from when to when the samples before and after
    it are; ``recording`` itself where it steps evenly."""
    parts = stretches(recording.run.time_s)
    if len(parts) == 1:
        return recording
    begin, end = max(parts, key=lambda part: part[1] - part[0])
    time_s = recording.run.time_s
    left_out = ([(float(time_s[0]), float(time_s[begin - 1]))] if begin else []) + (
        [(float(time_s[end]), float(time_s[-1]))] if end < len(time_s) else [])
    laws = recording.laws[begin:end]
    run = _slice(recording.run, begin, end)
    return Recording(run, laws, segments(run, laws), recording.dropped_samples,
                     recording.topic_counts, left_out)


def segments(run, laws):
    """{label: Run} of the stretches of constant law; labels repeat as ``law#2`` etc."""
    result = {}
    if not len(laws):
        return result
    cuts = np.flatnonzero(laws[1:] != laws[:-1]) + 1
    for begin, end in zip(np.r_[0, cuts], np.r_[cuts, len(laws)], strict=True):
        label = laws[begin] or '(no command)'
        n = sum(1 for key in result if key.split('#')[0] == label)
        result[label if n == 0 else f'{label}#{n + 1}'] = _slice(run, begin, end)
    return result


def _slice(run, begin, end):
    part = slice(begin, end)
    return Run(run.time_s[part], run.road_m[part],
               {name: value[part] for name, value in run.outputs.items()},
               run.current_A[part], run.force_N[part])
