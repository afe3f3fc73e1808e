"""Running a study's cases: each one as ``sus simulate`` would run it, in chunks on local
processes or a dask.distributed cluster, each chunk's rows kept on disk as it ends so that a
study stopped half way goes on where it stopped (docs/studies.md).
"""

import asyncio
import errno
import fcntl
import hashlib
import json
import math
import os
import queue
import shutil
import stat
import sys
import threading
import zlib
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import replace
from functools import partial
from multiprocessing import active_children, get_context
from pathlib import Path

from sus.batch import simulate_batch
from sus.config import ConfigError, build, build_model, section
from sus.metrics import vehicle_ride_metrics
from sus.simulation import simulate
from sus.study.spec import STANDARD_GRAVITY, VEHICLE_SECTIONS, files_read, read_files
from sus.study.worker import end_with_sweep
from sus_controller.laws import LAWS, make_law
from sus_plant.batch import batchable
from sus_road import make_road

#: Runs per chunk, the unit of work sent to a worker and kept on disk, and the runs of a
#: grid study stepped together (sus.batch): up to BATCH_RUNS, which the vectorised loops
#: need (a step of 64 runs cost a fifth of 64 single ones, of 16 runs half), fewer in a
#: study of fewer than CHUNKS_AT_LEAST chunks of them; never fewer than CHUNK_RUNS. Of the
#: study alone, not of its workers: a study stopped goes on on any number of them.
BATCH_RUNS = 64
CHUNKS_AT_LEAST = 16
#: Runs per chunk otherwise: a ride-limited speed case is a bisection of runs.
CHUNK_RUNS = 4
#: The vehicle parameter the roads are built on.
AXLES = 'vehicle.axle_positions_m'
#: How long a scheduler named by --scheduler has to answer.
SCHEDULER_TIMEOUT_S = 10.0
#: A bump run goes on this long after the last axle has left the bump, for the body to answer.
BUMP_SETTLE_S = 1.5
#: The metrics of a run's row (sus.metrics.ride_metrics with the travel limit and the coil
#: resistance), which a kept chunk's rows are checked for. All but the tyre-force extremes
#: are magnitudes (rms and peak values, a range, fractions, powers): never below 0.
RIDE_METRICS = (
    'cg_acceleration_rms_m_per_s2', 'pitch_acceleration_rms_rad_per_s2',
    'roll_acceleration_rms_rad_per_s2', 'pitch_rms_rad', 'roll_rms_rad',
    'pitch_rate_rms_rad_per_s', 'roll_rate_rms_rad_per_s', 'peak_body_displacement_m',
    'peak_cg_acceleration_m_per_s2', 'peak_pitch_rad', 'peak_roll_rad', 'ntf_min', 'ntf_max',
    'ntf_range', 'suspension_travel_max_m', 'suspension_travel_rms_m', 'wk_rms_m_per_s2',
    'vdv_m_per_s1_75', 'crest_factor', 'absorbed_power_W', 'tyre_lift_fraction',
    'travel_limit_fraction', 'coil_power_W')
SIGNED_METRICS = ('ntf_min', 'ntf_max')
#: The metrics that are no number where the body does not move (the crest factor, a peak
#: over an r.m.s. of 0: a flat road, a step of 0 m): NaN is a value of theirs.
UNDEFINED_AT_REST = ('crest_factor',)
#: The columns of a ride-limited-speed row (ride_limited_speed), and the words of two.
SPEED_COLUMNS = ('ride_limited_speed_m_per_s', 'criterion', 'limit', 'criterion_value',
                 'search', 'runs')
CRITERIA = ('absorbed_power_W', 'peak_cg_acceleration_g')
SEARCHES = ('at or above the range', 'below the range', 'found')


def chunks(cases, size=CHUNK_RUNS):
    """The cases in chunks of at most ``size``, each of one law (a batch steps one law), the
    cases that differ only in their road's speed side by side: they drive one road, drawn
    once (sus_road.iso8608 keeps the last few)."""
    def order(case):
        speed = f'{case.road}.speed_m_per_s'
        return (case.law, case.road,
                [(name, repr(value)) for name, value in case.values.items() if name != speed],
                case.index)

    found, current = [], []
    for case in sorted(cases, key=order):
        if current and (len(current) == size or current[-1].law != case.law):
            found.append(current)
            current = []
        current.append(case)
    if current:
        found.append(current)
    return found


def case_params(study, case, **extra):
    """The parameters of ``case`` ({dotted name: (value, source)}): the study's base, its
    axis values, then ``extra`` ({dotted name: value})."""
    params = dict(study.base)
    source = Path(f'{study.path} (case {case.index})')
    params.update({name: (value, source) for name, value in {**case.values, **extra}.items()})
    return params


def build_case(params, law_name, road_name):
    """(model, options, law, road) of parameters as case_params gives them."""
    model, options = build_model(params)
    return model, options, _law(params, law_name, model), _road(params, road_name, model)


def _law(params, name, model):
    return build(section(params, name), name, make_law, name, model.damper, model.vehicle)


def _road(params, name, model):
    return build(section(params, name), name, make_road, name, model.vehicle.axle_positions_m)


def check(study):
    """Build each distinct vehicle, law and road of the study once: a combination the
    core refuses (damping_min above damping_max) is a ConfigError before anything runs.

    Each part is built for the axis values it depends on, not for each case: a vehicle
    drawn a hundred times is built a hundred times, its laws and roads once each (a case
    built whole took 5 ms, a minute of checking for a study of 10 000 runs).
    """
    models, built = {}, set()
    for case in study.cases:
        extra = {} if study.speed is None else {
            f'{case.road}.speed_m_per_s': study.speed.speeds_m_per_s[0]}
        values = {**case.values, **extra}
        vehicle = _key(values, VEHICLE_SECTIONS)
        law = (case.law, _key(values, (case.law,)),
               vehicle if LAWS[case.law].needs_vehicle else _key(values, ('damper',)))
        road = (case.road, _key(values, (case.road,)), repr(values.get(AXLES)))
        if vehicle in models and law in built and road in built:
            continue
        params = case_params(study, case, **extra)
        if vehicle not in models:
            models[vehicle] = build_model(params)[0]
        if law not in built:
            _law(params, case.law, models[vehicle])
            built.add(law)
        if road not in built:
            _road(params, case.road, models[vehicle])
            built.add(road)


def _key(values, sections):
    """The axis values of ``values`` in ``sections``, as a key."""
    return tuple(sorted((name, repr(value)) for name, value in values.items()
                        if name.split('.')[0] in sections))


def chunk_runs(study):
    """Runs per chunk of ``study``."""
    if study.mode != 'offline':
        return 1   # a node-set run takes seconds: each is a chunk, kept as it ends
    if study.speed is not None:
        return CHUNK_RUNS
    return max(CHUNK_RUNS, min(BATCH_RUNS, math.ceil(len(study.cases) / CHUNKS_AT_LEAST)))


def _inputs(case):
    return {'case': case.index, 'law': case.law, 'road': case.road, 'draw': case.draw,
            **case.values}


def run_case(study, case, node_set=None):
    """The row of ``case``: its inputs and its metrics; ``node_set`` (run_on_nodes, folder,
    domain id) where a study of the node set runs it. An offline run the core refuses (one
    that diverged: its metrics are not finite) has its reason in ``problems`` and no
    metrics, as a node-set run that failed has."""
    row = _inputs(case)
    if node_set is not None:
        run_on_nodes, folder, domain_id = node_set
        row.update(run_on_nodes(study, case, case_params(study, case), folder, domain_id))
        return row
    try:
        row.update(_offline(study, case))
    except ValueError as error:
        row['problems'] = f'the run failed: {error}'
    return row


def _offline(study, case):
    """The metrics of ``case`` run offline: a grid's run, or a ride-limited speed's search."""
    if study.speed is not None:
        return ride_limited_speed(study, case)
    model, options, law, road = build_case(case_params(study, case), case.law, case.road)
    run = simulate(model, law, road, study.duration_s, **options)
    return vehicle_ride_metrics(run, model, study.start_s)


def run_chunk(study, cases, node_set=None):
    """[row of each case of ``cases``]: the unit of work of a worker. The cases of a grid
    study run offline are stepped together where they can be (sus.batch)."""
    if node_set is not None or study.speed is not None:
        return [run_case(study, case, node_set) for case in cases]
    batches, rows = {}, {}
    for case in cases:
        model, options, law, road = build_case(case_params(study, case), case.law, case.road)
        if batchable(model):
            batches.setdefault(tuple(sorted(options.items())), []).append(
                (case, model, law, road))
        else:
            rows[case.index] = run_case(study, case)
    for options, members in batches.items():
        cases_of, models, laws, roads = zip(*members, strict=True)
        found = simulate_batch(models, laws, roads, study.duration_s, study.start_s,
                               **dict(options))
        for case, metrics in zip(cases_of, found, strict=True):
            # A run that diverged: run alone, it says why, as it did before batches.
            rows[case.index] = {**_inputs(case), **metrics} if metrics is not None \
                else run_case(study, case)
    return [rows[case.index] for case in cases]


def computed_chunk(study, cases, node_set=None):
    """(files, rows): run_chunk's rows of ``cases`` and the files they read as the worker
    that ran them saw them, {path: SHA-256}, hashed before and after (None for one that
    changed meanwhile: its runs may have read either). The sweep keeps them with the rows,
    and takes the rows only for a study that read the same (Parts.save)."""
    before = read_files(study, cases)
    rows = run_chunk(study, cases, node_set)
    after = read_files(study, cases)
    return {path: digest if after[path] == digest else None
            for path, digest in before.items()}, rows


def ride_limited_speed(study, case):
    """The highest speed in the study's range at which ``case``'s criterion holds, found by
    bisection: absorbed power on a random road (over ``distance_m``), peak vertical CG
    acceleration on a bump. Assumes the criterion grows with speed, as NRMM does."""
    search = study.speed
    random_road = case.road == 'iso8608'
    criterion, limit = ('absorbed_power_W', search.absorbed_power_limit_W) if random_road \
        else ('peak_cg_acceleration_g', search.peak_acceleration_limit_g)
    runs = 0
    # The vehicle and law are the case's at every speed; the road is built for each.
    params = case_params(study, case)
    model, options = build_model(params)
    law = _law(params, case.law, model)

    def value_at(speed):
        nonlocal runs
        runs += 1
        road = _road(case_params(study, case, **{f'{case.road}.speed_m_per_s': speed}),
                     case.road, model)
        duration = speed_run_s(study, case, params, speed)
        metrics = vehicle_ride_metrics(simulate(model, law, road, duration, **options), model,
                                       min(study.start_s, duration / 2))
        if random_road:
            return metrics['absorbed_power_W']
        return metrics['peak_cg_acceleration_m_per_s2'] / STANDARD_GRAVITY

    low, high = search.speeds_m_per_s
    at_high = value_at(high)
    if at_high <= limit:
        speed, value, found = high, at_high, 'at or above the range'
    else:
        at_low = value_at(low)
        if at_low > limit:
            speed, value, found = math.nan, at_low, 'below the range'
        else:
            value, found = at_low, 'found'
            while high - low > search.tolerance_m_per_s:
                middle = 0.5 * (low + high)
                at_middle = value_at(middle)
                if at_middle <= limit:
                    low, value = middle, at_middle
                else:
                    high = middle
            speed = low
    return {'ride_limited_speed_m_per_s': speed, 'criterion': criterion, 'limit': limit,
            'criterion_value': value, 'search': found, 'runs': runs}


def speed_run_s(study, case, params, speed):
    """The simulated time of a ride-limited-speed run of ``case`` (its parameters
    ``params``) at ``speed``: ``distance_m`` of random road, or until the last axle has left
    the bump and BUMP_SETTLE_S more."""
    if case.road == 'iso8608':
        return study.speed.distance_m / speed
    axles, bump = params[AXLES][0], section(params, 'bump')
    distance_m = bump['start_m'][0] + (max(axles) - min(axles)) + bump['length_m'][0]
    return distance_m / speed + BUMP_SETTLE_S


class Stopped(KeyboardInterrupt):
    """A study stopped (Ctrl-C, SIGTERM) once its folder was taken: ``kept`` of its
    ``total`` runs are on disk, and running it again goes on from them."""

    def __init__(self, kept, total):
        super().__init__(kept, total)
        self.kept, self.total = kept, total


class Parts:
    """The study's folder: its description and each finished chunk's rows, one JSON file a
    chunk, written whole or not at all. Held by one sweep at a time (a lock on
    ``parts/.lock`` until ``release``): two writing one folder took each other's
    unfinished files.

    A chunk keeps what its rows were computed from ({'study': SHA-256 of study.json,
    'code': its fingerprint, 'files': those its runs read, as computed_chunk hashed them,
    'rows': SHA-256 of its rows as written, rows_digest}), and is taken only for the study,
    code and files of this one, each row one a run of its case gives (row_problem), its rows
    those written: rows never outlive their inputs, nor are another study's or edited ones
    taken.
    """

    def __init__(self, out, study):
        self.folder = Path(out) / 'parts'
        self.study = study
        marker = Path(out) / 'study.json'
        try:
            described = study.description()
            description = json.dumps(described, sort_keys=True, default=str)
            if not marker.exists() and _holds_files(Path(out)):
                raise ConfigError(f'{out}: holds files and no study.json: give an empty or '
                                  f'new folder as --out')
            self.folder.mkdir(parents=True, exist_ok=True)
            self._lock = _hold(self.folder / '.lock', out)
        except OSError as error:
            raise ConfigError(f'{out}: cannot write the study: {error.strerror}') from error
        #: What the study's rows are computed from: its description, code and files.
        self.identity = {'study': hashlib.sha256(description.encode()).hexdigest(),
                         'code': described['code'], 'files': described['files']}
        try:
            if not marker.exists():
                _write(marker, description)
            elif not marker.is_file() or marker.read_bytes() != description.encode():
                raise ConfigError(f'{out}: {_changed(_kept(marker), description, study)}: '
                                  f'give another --out, or remove {out} to start again')
        except OSError as error:
            self.release()
            raise ConfigError(f'{out}: cannot write the study: {error.strerror}') from error
        except BaseException:
            self.release()   # refused: another sweep may take the folder at once
            raise

    def path(self, number):
        return self.folder / f'chunk-{number:05d}.json'

    def computed_from(self, cases):
        """What the rows of ``cases`` must have been computed from to be this study's: it,
        by its code, from the files they read as the study read them."""
        files = self.identity['files']
        return {'study': self.identity['study'], 'code': self.identity['code'],
                'files': {path: files.get(path) for path in files_read(self.study, cases)}}

    def chunk(self, number, cases):
        """(rows, None) of chunk ``number``, of ``cases``, kept and taken; (None, None) if
        none is kept; (None, why) if the one kept is not taken: not a chunk, computed for
        another study, by other code or from other files, of other cases (the study cut in
        chunks of another size), or a row no run of its case gives."""
        try:
            chunk = json.loads(self.path(number).read_bytes())
        except FileNotFoundError:
            return None, None
        except (OSError, ValueError, RecursionError):
            return None, 'unreadable, or no JSON'
        problem = _chunk_problem(chunk, self.computed_from(cases), self.study, cases)
        return (None, problem) if problem else (chunk['rows'], None)

    def done(self, number, cases):
        """Whether chunk ``number``, of ``cases``, is kept and taken (``chunk``)."""
        return self.chunk(number, cases)[0] is not None

    def save(self, number, rows, files=None):
        """Keep ``rows`` as chunk ``number``, with what they were computed from: this study,
        its code and ``files`` (computed_chunk's; by default none)."""
        # The rows serialised once: the text written is the text hashed.
        text = _rows_text(rows)
        computed_from = {'study': self.identity['study'], 'code': self.identity['code'],
                         'files': files or {}, 'rows': _digest(text)}
        try:
            _write(self.path(number), f'{{"computed_from": '
                                      f'{json.dumps(computed_from, allow_nan=True)}, '
                                      f'"rows": {text}}}')
        except OSError as error:
            raise ConfigError(f'{self.path(number)}: cannot keep the chunk: {error.strerror};'
                              f' the chunks before it are kept, run the study again to go '
                              f'on') from error

    def kept(self, all_chunks):
        """The runs of ``all_chunks`` (the study's, in order) whose rows are on disk."""
        return sum(len(cases) for number, cases in enumerate(all_chunks)
                   if self.done(number, cases))

    def release(self):
        """Let another sweep take the folder."""
        self._lock.close()

    def rows(self, all_chunks):
        """Every row of ``all_chunks`` (the study's, in order), in case order, each chunk
        checked again as it is read: no table is written of rows not taken."""
        rows = []
        for number, cases in enumerate(all_chunks):
            kept, problem = self.chunk(number, cases)
            if kept is None:
                raise ConfigError(f'{self.path(number)}: {problem or "gone"} since it was '
                                  f'kept: run the study again to run it again')
            rows += kept
        return sorted(rows, key=lambda row: row['case'])


def _rows_text(rows):
    """The JSON text of a chunk's ``rows``: the same for rows read back from it (json
    writes each float by its repr, which reads back to the same float, and keeps the order
    of each row's keys), other for rows edited in any digit."""
    return json.dumps(rows, allow_nan=True)


def _digest(text):
    return hashlib.sha256(text.encode()).hexdigest()


def rows_digest(rows):
    """SHA-256 of ``rows`` as a chunk writes them (Parts.save): what it keeps of them in
    its ``computed_from``, checked as it is read."""
    return _digest(_rows_text(rows))


def _chunk_problem(chunk, computed_from, study, cases):
    """Why ``chunk`` (a chunk file read) is not the chunk of ``cases`` of ``study``, whose
    rows are ``computed_from`` (Parts.computed_from); None if it is."""
    if not isinstance(chunk, dict) or not isinstance(chunk.get('rows'), list) or \
            not isinstance(chunk.get('computed_from'), dict):
        return 'no rows with what they were computed from (a chunk of an older sus?)'
    kept = chunk['computed_from']
    if kept.get('code') != computed_from['code']:
        return 'computed by other code'
    if kept.get('study') != computed_from['study']:
        return 'computed for another study'
    if kept.get('files') != computed_from['files']:
        files = kept['files'] if isinstance(kept.get('files'), dict) else {}
        other = [path for path, digest in computed_from['files'].items()
                 if files.get(path) != digest]
        return f'computed from other inputs ({", ".join(other) or "other files"})'
    rows = chunk['rows']
    if [row.get('case') if isinstance(row, dict) else None for row in rows] != \
            [case.index for case in cases]:
        return 'of other cases (the study cut in chunks of another size)'
    for case, row in zip(cases, rows, strict=True):
        problem = row_problem(study, case, row)
        if problem:
            return problem
    # Last: a row edited to another a run could give (a metric made 0.5, or a digit
    # changed) has no other tell.
    try:
        digest = rows_digest(rows)
    except (TypeError, ValueError, RecursionError):
        digest = None
    if kept.get('rows') != digest:
        return ('its rows differ from those written (edited since?)' if 'rows' in kept
                else 'no hash of its rows (a chunk of an older sus?)')
    return None


def row_problem(study, case, row):
    """Why ``row`` is not a row a run of ``case`` of ``study`` gives: its inputs the case's,
    then a run's results (finite metrics, magnitudes not below 0) or a failed run's (its
    problems and no metrics); None if it is."""
    inputs = _inputs(case)
    for name, value in inputs.items():
        if name not in row:
            return f'case {case.index}: no {name}'
        if row[name] != value:
            return f"case {case.index}: {name} is {row[name]!r}, the study's is {value!r}"
    problem = _results_problem(study, {name: value for name, value in row.items()
                                       if name not in inputs})
    return None if problem is None else f'case {case.index}: {problem}'


def _results_problem(study, results):
    problems = results.get('problems')
    if problems is not None and not isinstance(problems, str):
        return f'problems is {problems!r}, no text'
    if study.mode != 'offline':
        return _node_results_problem(results)
    if problems is not None:   # a failed run: its reason, and nothing else
        return 'problems is empty' if not problems else _columns_problem(results,
                                                                          ('problems',))
    columns = RIDE_METRICS if study.speed is None else SPEED_COLUMNS
    problem = _columns_problem(results, columns)
    if problem is not None:
        return problem
    if study.speed is None:
        return _metrics_problem(results, RIDE_METRICS)
    return _speed_problem(study, results)


def _columns_problem(results, columns):
    """Unless ``results`` has exactly ``columns``, the first one it lacks or has besides."""
    for name in results:
        if name not in columns:
            return f'{name}: not a column of the row'
    for name in columns:
        if name not in results:
            return f'no {name}'
    return None


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _metrics_problem(results, names):
    for name in names:
        value = results[name]
        if name in UNDEFINED_AT_REST and _is_number(value) and math.isnan(value):
            continue
        if not _is_number(value) or not math.isfinite(value):
            return f'{name} is {value!r}, no finite number'
        if value < 0 and name not in SIGNED_METRICS:
            return f'{name} is {value!r}, below 0'
    return None


def _speed_problem(study, results):
    """Why the results of a ride-limited-speed row are none its search gives."""
    for name, words in (('criterion', CRITERIA), ('search', SEARCHES)):
        if results[name] not in words:
            return f'{name} is {results[name]!r}, not one of {", ".join(words)}'
    runs, speed = results['runs'], results['ride_limited_speed_m_per_s']
    if not isinstance(runs, int) or isinstance(runs, bool) or runs < 1:
        return f'runs is {runs!r}, no count of runs'
    low, high = study.speed.speeds_m_per_s
    below = results['search'] == 'below the range'
    if not _is_number(speed) or (not math.isnan(speed) if below
                                   else not low <= speed <= high):
        return f'ride_limited_speed_m_per_s is {speed!r}, not what a search {results["search"]}' \
               f' finds'
    return _metrics_problem(results, ('limit', 'criterion_value'))


def _node_results_problem(results):
    """Why the results of a node-set row are none run_on_nodes gives: its bag and problems,
    the metrics where the run had none, and the run's timing (numbers: NaN where it
    measured none)."""
    for name in ('bag', 'problems'):
        if not isinstance(results.get(name), str):
            return f'{name} is {results.get(name)!r}, no text'
    metrics = [name for name in RIDE_METRICS if name in results]
    if results['problems'] and metrics:
        return f'{metrics[0]}: in the row of a run that failed'
    if not results['problems'] and len(metrics) < len(RIDE_METRICS):
        return f'no {next(name for name in RIDE_METRICS if name not in results)}'
    for name, value in results.items():
        if name not in ('bag', 'problems', *RIDE_METRICS) and not _is_number(value):
            return f'{name} is {value!r}, no number'
    return _metrics_problem(results, metrics)


def _holds_files(out):
    """Whether the folder ``out`` holds anything but what a sweep makes before it writes
    study.json (parts/.lock): the files of its user, which a study must not overwrite."""
    made = {out / 'parts', out / 'parts' / '.lock'}
    return out.is_dir() and any(path not in made for path in out.rglob('*'))


def _kept(marker):
    """The description a study folder keeps (its study.json ``marker``), read; ConfigError
    naming it if it is damaged: no file, no JSON, or no description of a study. Read, never
    written: its rows are the user's to recover."""
    try:
        kept = json.loads(marker.read_bytes()) if marker.is_file() else None
    except (ValueError, RecursionError):   # not UTF-8, not JSON, nested past the parser
        kept = None
    # The keys every study.json has held (sus, files and code came later: an old one goes
    # without them, and is refused as of another sus).
    shape = {'kind': str, 'base': dict, 'cases': list}
    later = {'sus': str, 'files': dict, 'code': str}
    if not isinstance(kept, dict) or not all(
            isinstance(kept.get(key), kind) for key, kind in shape.items()) or not all(
            isinstance(kept.get(key, kind()), kind) for key, kind in later.items()):
        raise ConfigError(f'{marker}: damaged (no description of a study): give another '
                          f'--out, or remove {marker.parent} to start again')
    return kept


def _changed(old, description, study):
    """What the study kept in a folder (its study.json read, ``old``) differs in from the one
    of ``description`` (of ``study``): the sus that made it, its code, a file its cases
    read, a parameter of its base (naming the params file it comes from now), or the
    study."""
    new = json.loads(description)
    if old.get('sus') != new['sus']:
        return (f'its study read other inputs: sus {old.get("sus", "of unknown version")} '
                f'made it, this is sus {new["sus"]}')
    if old.get('code') != new['code']:
        return (f"sus's code changed since the study began (code "
                f"{old.get('code', 'unknown')[:12]} then, {new['code'][:12]} now), its rows "
                f'would mix two codes')
    files = old.get('files', {})
    for path, digest in new['files'].items():
        if files.get(path, digest) != digest:
            return f'its study read other inputs: {path} holds other data now'
    then, now = old.get('base', {}), new['base']
    for name in sorted(set(then) | set(now)):
        if name not in then or name not in now or then[name] != now[name]:
            source = study.base[name][1] if name in study.base else 'no params file'
            value = repr(now[name]) if name in now else 'nothing'
            return (f'its study read other inputs: {source} gives {name} {value} now, '
                    f'{repr(then[name]) if name in then else "nothing"} then')
    differing = sorted(key for key in set(old) | set(new) if old.get(key) != new.get(key))
    return f'holds the results of another study (its study.json differs in ' \
           f'{", ".join(differing)})'


def _hold(path, out):
    """``path`` open and locked, this process's id written in it (the lock goes with the
    file object); ConfigError naming the holder if another sweep holds it, or naming
    ``path`` if it is no lock of a sweep (a file, folder or symlink of the user's), left as
    it is."""
    try:
        # O_NOFOLLOW: a symlink there is refused, not followed to the file it names and
        # truncated; O_NONBLOCK: a FIFO there is refused, not waited on.
        descriptor = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK,
                             0o644)
    except OSError as error:
        if error.errno not in (errno.ELOOP, errno.EISDIR, errno.ENXIO):
            raise
        _refuse_lock(path)
    lock = os.fdopen(descriptor, 'r+')
    try:
        if not _is_lock(lock):
            _refuse_lock(path)
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.seek(0)
        holder = lock.read(20).strip()
        lock.close()
        raise ConfigError(f'{out}: another sweep (pid {holder or "unknown"}) is writing it: '
                          f'wait for it to end, or give another --out') from None
    except BaseException:
        lock.close()
        raise
    lock.seek(0)
    lock.truncate()
    lock.write(str(os.getpid()))
    lock.flush()
    return lock


#: A sweep's lock holds its process id and nothing else (empty a moment, as it is made).
LOCK_BYTES = 20


def _is_lock(lock):
    """Whether the open file ``lock`` is one a sweep made: a plain file of its own (no
    other name linked to it) holding a process id, or nothing."""
    status = os.fstat(lock.fileno())
    if not stat.S_ISREG(status.st_mode) or status.st_nlink != 1 \
            or status.st_size > LOCK_BYTES:
        return False
    try:
        text = lock.read(LOCK_BYTES)
    except UnicodeDecodeError:
        return False
    return text == '' or text.isascii() and text.isdigit()


def _refuse_lock(path):
    what = 'a symlink' if path.is_symlink() else 'a folder' if path.is_dir() else 'a file' \
        if path.is_file() else 'no plain file'
    raise ConfigError(f"{path}: {what}, not a sweep's lock: move it away, then run the study "
                      f"again")


@contextmanager
def written_aside(path):
    """A path beside ``path`` to write, moved onto ``path`` once the block ends without an
    error: a file cut short (Ctrl-C, a full disk) never stands for the one it replaces."""
    temporary = path.with_name(path.name + '.tmp')
    try:
        yield temporary
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)   # not moved: cut short


def _write(path, text):
    with written_aside(path) as temporary:
        temporary.write_text(text)


def run_study(study, out, workers=1, scheduler=None, progress=None, run_on_nodes=None,
              domain_id=0):
    """Run every case of ``study`` not already in ``out`` and return all its rows.

    ``workers`` local processes (1: this one), or the dask.distributed scheduler at
    ``scheduler`` (an address such as tcp://host:8786). A study of the node set runs each
    case by ``run_on_nodes`` (sus.bench.study.run_on_nodes: the core knows no ROS),
    ``workers`` at once, on ROS domains ``domain_id`` on, their bags in ``out``/runs.
    ``progress(done, total)`` is called as chunks end. Stopped (KeyboardInterrupt) once
    ``out`` is taken, it raises Stopped.
    """
    if study.mode != 'offline' and scheduler is not None:
        raise ConfigError(f'{study.path}: mode: a study of the node set ({study.mode}) runs '
                          f'on this machine, not on a cluster: leave out --scheduler')
    if study.mode != 'offline' and run_on_nodes is None:
        raise ValueError('a study of the node set needs run_on_nodes')
    check(study)
    # The scheduler answers before anything is written: one that does not leaves no folder.
    client = None if scheduler is None else _client(scheduler)
    try:
        parts = Parts(out, study)
    except BaseException:
        _close(client)
        raise
    out = Path(out)
    all_chunks = chunks(study.cases, chunk_runs(study))
    total = len(study.cases)
    try:
        todo = _todo(parts, all_chunks)
        done = total - sum(len(all_chunks[number]) for number in todo)
        if progress:
            progress(done, total)
        if study.mode == 'offline':
            completed = _completed(study, all_chunks, todo, workers, client)
        else:
            completed = _on_node_sets(study, all_chunks, todo, (run_on_nodes, out / 'runs'),
                                      range(domain_id, domain_id + workers))
        read_other = set()   # the files a chunk's runs read otherwise than the study did
        for number, (files, rows) in completed:
            parts.save(number, rows, files)
            read_other |= {path for path, digest in
                           parts.computed_from(all_chunks[number])['files'].items()
                           if files.get(path) != digest}
            done += len(rows)
            if progress:
                progress(done, total)
        # Each run reads its CSV road itself: one changed meanwhile gave runs of both. Its
        # chunks say so: put back, the runs of the other file are run again.
        files = parts.identity['files']
        changed = sorted(read_other | {path for path, digest in read_files(study).items()
                                       if files[path] != digest})
        if changed:
            raise ConfigError(f'{study.path}: {", ".join(changed)} changed while the study '
                              f'ran, so its runs read both: put it back and run the study '
                              f'again (the runs that read another are run again), or remove '
                              f'{out} to start again')
        rows = parts.rows(all_chunks)
        for number, bag in keep_histories(study, out / 'runs',
                                          parts.identity['study']).items():
            rows[number]['bag'] = str(bag.resolve())
        return rows
    except KeyboardInterrupt:
        raise Stopped(parts.kept(all_chunks), total) from None
    finally:
        parts.release()
        _close(client)


def _close(client):
    if client is not None:
        client.close()


def _todo(parts, all_chunks):
    """The numbers of the chunks of ``all_chunks`` to run: those not kept, or kept and not
    taken, which are said in one line."""
    todo, refused = [], []
    for number, cases in enumerate(all_chunks):
        rows, problem = parts.chunk(number, cases)
        if rows is None:
            todo.append(number)
        if problem:
            refused.append(f'{parts.path(number).name}: {problem}')
    if refused:
        more = f' (and {len(refused) - 1} more)' if len(refused) > 1 else ''
        print(f"sus sweep: {parts.folder}: {len(refused)} kept chunk"
              f"{'s are' if len(refused) > 1 else ' is'} not this study's rows, run again: "
              f"{refused[0]}{more}", file=sys.stderr)
    return todo


def keep_histories(study, folder, study_hash):
    """{case number: bag}: the time histories of the cases of ``study.histories``, each
    run alone (as its row was, to the bit) and written as the bag its node-set run would
    have recorded, ``folder``/case-NNNNN, and those kept there by an earlier run of the
    study (``study_hash``: Parts.identity's). A bag already there is kept if whole
    (bag_damage) and this case's (not_this_history: its run description names this study
    and case); a damaged one, another's, or a folder that is no bag, is written again. A
    symlink there, or a file, is refused and left as it is. A study of the node set: the
    bags of its runs."""
    # The folder listed once: a study of a million cases and no history is not a million
    # looks.
    listed = sorted(folder.glob('case-[0-9][0-9][0-9][0-9][0-9]')) if folder.is_dir() else []
    kept = [number for number in (int(path.name[len('case-'):]) for path in listed)
            if number < len(study.cases) and (_is_bag(folder / f'case-{number:05d}')
                                              or (folder / f'case-{number:05d}').is_symlink())]
    for number in kept:
        _refuse_link(folder / f'case-{number:05d}', number)
    if study.mode != 'offline':
        return {number: folder / f'case-{number:05d}' for number in kept}
    histories = sorted({*study.histories, *kept})
    _refuse_link(folder / '.partial', None)   # removed in: a link would remove elsewhere
    for number in histories:
        bag = folder / f'case-{number:05d}'
        _refuse_link(bag, number)
        if _is_bag(bag):
            damage = bag_damage(bag)
            if damage is None:
                other = not_this_history(bag, study_hash, number)
                if other is None:
                    continue
                print(f'sus sweep: {bag}: not the time history of case {number} ({other}), '
                      f'written again', file=sys.stderr)
            else:
                print(f'sus sweep: {bag}: damaged ({damage}), written again', file=sys.stderr)
        elif bag.exists() and not bag.is_dir():
            raise ConfigError(f'{bag}: in the way of the time history of case {number} (not '
                              f'a bag): move it away, then run the study again')
        _write_history(study, number, bag, study_hash)
    try:
        (folder / '.partial').rmdir()
    except OSError:
        pass   # none made, or another sweep's bag in it
    return {number: folder / f'case-{number:05d}' for number in histories}


def _refuse_link(path, number):
    """ConfigError naming ``path`` if it is a symlink: a bag there would be another's, named
    in the table by its target, and one written there would be written where it points."""
    if path.is_symlink():
        what = 'the time history of a case' if number is None else \
            f'the time history of case {number}'
        raise ConfigError(f'{path}: a symlink in the way of {what} (a study keeps its own '
                          f'bags): move it away, then run the study again')


def not_this_history(bag, study_hash, number):
    """Why the whole bag ``bag`` is not the time history of case ``number`` of the study
    whose study.json hashes to ``study_hash``, as its run description (metadata.yaml
    custom_data) says and its files are: of another study, another case, or a file of it a
    link (another bag's, which a bag of its own never is); None if it is."""
    from sus.bag import metadata
    from sus.bag.errors import BagError

    try:
        information = metadata.read(bag)
        custom = metadata.decode_custom(information.get('custom_data'))
        names = metadata.file_names(information, bag)
    except BagError:
        return 'its run description does not read'
    if custom.get('study_sha256') != study_hash:
        return 'its run description is of another study'
    case = custom.get('case')
    if type(case) is not int or case != number:
        return f'its run description says case {case!r}'
    for name in (metadata.FILE_NAME, *names):
        try:
            status = os.lstat(bag / name)
        except OSError as error:
            return f'{name}: {error.strerror}'
        if not stat.S_ISREG(status.st_mode) or status.st_nlink != 1:
            return f'{name}: a link, not a file of its own'
    return None


def _write_history(study, number, bag, study_hash):
    """Run case ``number`` of ``study`` (its study.json hashing to ``study_hash``) alone and
    write its time history as the bag ``bag`` (what is there removed)."""
    from sus.bag.describe import describe
    from sus.bag.offline import write_run_bag

    case = study.cases[number]
    params = case_params(study, case)
    model, options, law, road = build_case(params, case.law, case.road)
    run = simulate(model, law, road, study.duration_s, **options)
    # Written aside, then moved in: a bag cut short (Ctrl-C, a full disk) is not taken for
    # one, and is written again.
    aside = bag.parent / '.partial' / bag.name
    try:
        for unfinished in (aside, bag):
            if unfinished.exists():
                shutil.rmtree(unfinished)
        aside.parent.mkdir(parents=True, exist_ok=True)
        write_run_bag(run, aside, describe(
            'offline', case.road, controllers=[case.law], params=params, law=case.law,
            study=str(study.path.resolve()), study_sha256=study_hash, case=number,
            duration_s=study.duration_s, start_s=study.start_s))
        os.replace(aside, bag)
    except OSError as error:
        raise ConfigError(f'{error.filename or bag}: cannot keep the time history of case '
                          f'{number}: {error.strerror}; the rows are kept, run the study '
                          f'again to go on') from error


def _is_bag(path):
    from sus.bag import metadata

    return (path / metadata.FILE_NAME).is_file()


def bag_damage(bag):
    """Why the bag folder ``bag`` (with a metadata.yaml) is not whole, cheaply: its
    metadata.yaml does not read, or a file it lists is missing or cut short (no MCAP
    footer, or a summary failing its CRC: what a writer killed, a full disk or a cut copy
    leave); None if whole. The ends of each file are read, not its chunks."""
    from sus.bag import metadata
    from sus.bag.errors import BagError

    try:
        names = metadata.file_names(metadata.read(bag), bag)
    except BagError:
        return f'its {metadata.FILE_NAME} does not read'
    for name in names:
        try:
            whole = _mcap_whole(bag / name)
        except OSError as error:
            return f'{name}: {error.strerror}'
        if not whole:
            return f'{name} cut short (no whole MCAP footer and summary)'
    return None


def _mcap_whole(path):
    """Whether the MCAP file ``path`` begins with its magic and ends with a footer whose
    summary is whole (its CRC, where it has one)."""
    from mcap.opcode import Opcode

    from sus.bag.records import _FOOTER, _PREFIX, MAGIC

    tail = _FOOTER.size + len(MAGIC)
    with open(path, 'rb') as stream:
        size = stream.seek(0, os.SEEK_END)
        if size < len(MAGIC) + tail:
            return False
        stream.seek(0)
        start = stream.read(len(MAGIC))
        stream.seek(size - tail)
        footer = stream.read()
        opcode, length, summary, _, crc = _FOOTER.unpack(footer[:_FOOTER.size])
        framed = start == MAGIC and footer[-len(MAGIC):] == MAGIC and \
            opcode == Opcode.FOOTER and length == _FOOTER.size - _PREFIX.size
        if not framed or not (summary == 0 or len(MAGIC) <= summary <= size - tail):
            return False
        if not (summary and crc):
            return True   # no summary, or one written without its CRC
        stream.seek(summary)
        return zlib.crc32(stream.read(size - len(MAGIC) - 4 - summary)) == crc


def _completed(study, all_chunks, todo, workers, client):
    """(chunk number, computed_chunk's (files, rows)) of each chunk of ``todo`` as it
    ends: in this process, ``workers`` local ones, or on the cluster of dask ``client``."""
    if workers > 1 or client is not None:
        # Sent without its cases, each chunk bringing its own: the cases of 10 000 runs
        # pickled took 20 ms, each way, for every chunk.
        study = replace(study, cases=[])
    if client is not None:
        yield from _on_cluster(client, study, all_chunks, todo)
    elif workers == 1:
        for number in todo:
            yield number, computed_chunk(study, all_chunks[number])
    else:
        # spawn: a worker starts clean, without the threads or state of this process.
        pool = ProcessPoolExecutor(workers, mp_context=get_context('spawn'),
                                   initializer=end_with_sweep, initargs=(os.getpid(),))
        try:
            futures = {pool.submit(computed_chunk, study, all_chunks[n]): n for n in todo}
            for future in as_completed(futures):
                yield futures[future], future.result()
        except BrokenProcessPool:
            raise ConfigError('a worker process died (killed, or out of memory); the chunks '
                              'that ended are kept, run the study again to go on') from None
        except KeyboardInterrupt:
            # A SIGTERM reaches this process alone (Ctrl-C, the whole group): the runs under
            # way are stopped too, not waited for.
            for worker in active_children():
                worker.terminate()
            raise
        finally:
            # Stopped (Ctrl-C, an error): the chunks not started are dropped, not run.
            pool.shutdown(wait=True, cancel_futures=True)


def _on_node_sets(study, all_chunks, todo, runner, domain_ids):
    """(chunk number, computed_chunk's (files, rows)) of each chunk of ``todo`` as it ends,
    each run by a thread on a ROS domain no other running chunk has (the work is in
    the nodes' processes); ``runner`` is (run_on_nodes, folder). Stopped (Ctrl-C, an error),
    the runs under way are stopped too, and their rows dropped."""
    run_on_nodes, folder = runner
    cancelled = threading.Event()
    free = queue.SimpleQueue()
    for domain_id in domain_ids:
        free.put(domain_id)

    def run(number):
        domain_id = free.get()
        try:
            return computed_chunk(study, all_chunks[number],
                                  (partial(run_on_nodes, cancelled=cancelled), folder,
                                   domain_id))
        finally:
            free.put(domain_id)

    pool = ThreadPoolExecutor(len(domain_ids))
    futures = {pool.submit(run, number): number for number in todo}
    try:
        for future in as_completed(futures):
            yield futures[future], future.result()
    finally:
        running = sum(future.running() for future in futures)
        if running:
            print(f'sus sweep: stopping the runs under way ({running})', file=sys.stderr)
        cancelled.set()
        pool.shutdown(wait=True, cancel_futures=True)


def _client(scheduler):
    """A dask.distributed Client of ``scheduler``; ConfigError if dask is not installed or
    the scheduler does not answer."""
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError('--scheduler needs dask.distributed: pip install "sus[study]"') \
            from None
    try:
        asyncio.run(_answers(scheduler))
        return Client(scheduler, timeout=f'{SCHEDULER_TIMEOUT_S}s')
    except (OSError, ValueError) as error:   # ValueError: no scheduler's address
        raise ConfigError(f'--scheduler {scheduler}: cannot reach it: {error}') from None


def _on_cluster(client, study, all_chunks, todo):
    from distributed import as_completed as completed

    futures = {client.submit(computed_chunk, study, all_chunks[n], pure=False): n
               for n in todo}
    for future in completed(futures):
        yield futures[future], future.result()


async def _answers(scheduler):
    """Connect to ``scheduler`` and close again; OSError (TimeoutError) unless it answers
    dask's handshake within SCHEDULER_TIMEOUT_S. Client bounds the connection, not the
    handshake after it: a server that takes the connection and says nothing (an HTTP server
    on the port) held it for good."""
    from distributed.comm import connect

    try:
        comm = await asyncio.wait_for(connect(scheduler, timeout=SCHEDULER_TIMEOUT_S),
                                      SCHEDULER_TIMEOUT_S)
    except TimeoutError:
        raise TimeoutError(f'no answer as a dask scheduler in {SCHEDULER_TIMEOUT_S:g} s') \
            from None
    await comm.close()
