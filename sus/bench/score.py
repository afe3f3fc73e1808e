"""The scorecard: ride and timing figures of each scenario against passive damping, and the
suite's thresholds.

The rows are a table of (key, label, unit, better). Ride rows are keys of
sus.metrics.ride_metrics; a key it does not return is left out of the scorecard until it
does. Timing rows come from the plant's /diagnostics in the bag. The reference is passive
damping on the same road, run offline (in lockstep a node run equals it bit for bit).
"""

import math
from dataclasses import dataclass, field

from sus.config import load_law, load_model, load_road
from sus.metrics import vehicle_ride_metrics
from sus.simulation import simulate

REFERENCE_LAW = 'passive'
# A reference figure below this is zero up to rounding: no ratio is taken to it.
NEGLIGIBLE = 1e-9


@dataclass(frozen=True)
class Row:
    """One scorecard figure; ``better`` is 'lower' or 'higher'."""

    key: str
    label: str
    unit: str
    better: str


RIDE_ROWS = (
    Row('cg_acceleration_rms_m_per_s2', 'CG acceleration rms', 'm/s²', 'lower'),
    Row('wk_rms_m_per_s2', 'ISO 2631-1 Wk-weighted rms a_w', 'm/s²', 'lower'),
    Row('vdv_m_per_s1_75', 'vibration dose value', 'm/s^1.75', 'lower'),
    Row('absorbed_power_W', 'absorbed power (6 W criterion)', 'W', 'lower'),
    Row('pitch_rms_rad', 'pitch rms', 'rad', 'lower'),
    Row('roll_rms_rad', 'roll rms', 'rad', 'lower'),
    Row('ntf_range', 'normalised tyre force range', '-', 'lower'),
    Row('tyre_lift_fraction', 'time with tyre force near zero', '-', 'lower'),
    Row('suspension_travel_max_m', 'suspension travel max', 'm', 'lower'),
    Row('travel_limit_fraction', 'suspension travel / its limit', '-', 'lower'),
    Row('coil_power_W', 'MR coil power', 'W', 'lower'),
)
TIMING_ROWS = (
    Row('latency_p50_us', 'command latency p50', 'us', 'lower'),
    Row('latency_p99_us', 'command latency p99', 'us', 'lower'),
    Row('deadline_misses', 'deadline misses', 'steps', 'lower'),
    Row('commands_in_time_percent', 'commands in time', '%', 'higher'),
    Row('commands_rejected', 'commands rejected', '-', 'lower'),
    Row('fail_safe_events', 'fail-safe events', '-', 'lower'),
    Row('road_samples_late', 'road samples late', '-', 'lower'),
)
SCORE_KEYS = {row.key: row for row in RIDE_ROWS + TIMING_ROWS}


@dataclass
class ScenarioScore:
    """The figures of one scenario: values, passive's, their ratio, and what failed."""

    scenario: str
    values: dict
    reference: dict
    problems: list = field(default_factory=list)
    missed: list = field(default_factory=list)    # thresholds not met, as sentences
    duration_s: float | None = None       # the scenario's plant time [s]
    cut_short_at_s: float | None = None   # where a run that ended early ends [s]

    @property
    def passed(self):
        return not self.problems and not self.missed

    def ratio(self, key):
        """value / passive's, None where passive's is (nearly) zero (roll on a road without
        roll, for one) or the run was cut short: its figures are of part of the road,
        passive's of all of it."""
        value, reference = self.values.get(key), self.reference.get(key)
        if value is None or reference is None or abs(reference) < NEGLIGIBLE \
                or self.cut_short_at_s is not None:
            return None
        return value / reference


def reference_metrics(scenario, vehicle_files=None, controller_files=None):
    """ride_metrics of passive damping on ``scenario``'s road, offline."""
    model, options = load_model(vehicle_files)
    road = load_road(scenario.road, model.vehicle.axle_positions_m,
                     overrides=scenario.road_params)
    run = simulate(model, load_law(REFERENCE_LAW, model.damper, controller_files), road,
                   scenario.duration_s, **options)
    return vehicle_ride_metrics(run, model)


def timing_values(outcome):
    """The timing rows of an Outcome from the plant's last diagnostics (empty if none)."""
    loop, controller = outcome.loop, outcome.controller_status
    if loop is None:
        return {}
    in_time = loop.commands_in_time_percent
    if outcome.mode == 'lockstep':
        misses = loop.command_timeouts
    else:
        misses = int(round(loop.steps * (1.0 - in_time / 100.0)))
    return {
        'latency_p50_us': loop.latency_us[0],
        'latency_p99_us': loop.latency_us[1],
        'deadline_misses': misses,
        'commands_in_time_percent': in_time,
        'commands_rejected': loop.commands_rejected,
        'fail_safe_events': controller.fail_safe_events if controller is not None else 0,
        'road_samples_late': loop.road_samples_late,
    }


def score(outcome, reference, thresholds):
    """ScenarioScore of an Outcome against passive's ``reference`` metrics and the
    scenario's ``thresholds`` ({key: {bound: value}})."""
    result = ScenarioScore(outcome.scenario, {}, reference, list(outcome.problems),
                           duration_s=outcome.duration_s, cut_short_at_s=outcome.cut_short_at_s)
    if outcome.recording is not None:
        ride = vehicle_ride_metrics(outcome.recording.run, load_model()[0])
        result.values.update({row.key: ride[row.key] for row in RIDE_ROWS if row.key in ride})
    result.values.update(timing_values(outcome))
    if outcome.commands_not_finite:
        result.problems.append(f'{outcome.commands_not_finite} of {outcome.commands} commands '
                               f'held a NaN or infinite current')
    if result.values.get('commands_rejected'):
        result.problems.append(f'{result.values["commands_rejected"]} commands rejected by '
                               f'the plant' + _aside(_last(outcome.loop.last_rejection)))
    if result.values.get('fail_safe_events'):
        status = outcome.controller_status
        # The plant tells an event once it has ended; one not ended, by its first step.
        engaged = f'engaged from step {status.fail_safe_since_step} to the end' \
            if status.fail_safe == 'engaged' else ''
        result.problems.append(f'{result.values["fail_safe_events"]} fail-safe events'
                               + _aside(_last(status.last_fail_safe), engaged))
    if result.values.get('road_samples_late'):
        # The plant held the last road sample: it integrated a road other than the scenario's.
        result.problems.append(f'{result.values["road_samples_late"]} road samples late: the '
                               f'plant stepped on a stale road')
    not_finite = [key for key, value in result.values.items() if not math.isfinite(value)]
    if not_finite:
        result.problems.append('non-finite figures: ' + ', '.join(not_finite))
    if not result.problems:
        result.missed = missed_thresholds(result, thresholds)
    return result


def _last(text):
    return f'last: {text}' if text else ''


def _aside(*texts):
    """' (text; text)' of those of ``texts`` that say something; '' if none does."""
    told = [text for text in texts if text]
    return f' ({"; ".join(told)})' if told else ''


def missed_thresholds(result, thresholds):
    """Sentences for each threshold ``result`` misses; thresholds on keys without a value
    (a metric not measured yet) are not judged, and a NaN misses every threshold on it."""
    missed = []
    for key, bounds in thresholds.items():
        for bound, limit in bounds.items():
            value = result.ratio(key) if bound.endswith('_ratio') else result.values.get(key)
            if value is None:
                continue
            high = bound.startswith('max')
            what = f'{key} / passive' if bound.endswith('_ratio') else key
            if math.isnan(value):
                missed.append(f'{what} = nan, not a number to hold to {bound} {limit:g}')
            elif (value > limit) if high else (value < limit):
                missed.append(f'{what} = {value:.4g}, {"above" if high else "below"} '
                              f'{bound} {limit:g}')
    return missed


def overall(scores):
    """{key: value} over all scenarios: the geometric mean ratio to passive of each ride
    row, and the worst value of each timing row; from the scenarios without problems."""
    good = [s for s in scores if not s.problems]
    result = {}
    for row in RIDE_ROWS:
        ratios = [r for s in good if (r := s.ratio(row.key)) is not None]
        if ratios and all(r > 0 for r in ratios):
            result[row.key] = math.exp(sum(map(math.log, ratios)) / len(ratios))
    for row in TIMING_ROWS:
        values = [s.values[row.key] for s in good if row.key in s.values]
        if values:
            result[row.key] = max(values) if row.better == 'lower' else min(values)
    return result
