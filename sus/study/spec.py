"""Study files: what a design study varies, read and checked, and expanded into its runs
(docs/studies.md).

A study names the laws and roads it runs and its axes: dotted parameter names (the sections
of config/*.yaml: ``vehicle.sprung_mass_kg``, ``continuous_skyhook.skyhook_gain_N_s_per_m``,
``iso8608.road_class``) with a list of values, a range, or a random distribution drawn
``draws`` times from ``seed``. Every key and every value is checked before anything runs; an
error names the file and the key.
"""

import functools
import hashlib
import importlib
import itertools
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sus import __version__
from sus.config import (
    SECTIONS,
    ConfigError,
    config_dir,
    default_files,
    load_params,
    read_yaml,
)
from sus_controller.laws import LAWS
from sus_road import ROAD_SCHEMAS

KINDS = ('grid', 'ride_limited_speed')
#: How a grid study runs its cases: the offline core, or the node set (sus bench's runs).
MODES = ('offline', 'lockstep', 'realtime')
#: The sections a case's vehicle is built from (config/vehicle.yaml).
VEHICLE_SECTIONS = ('vehicle', 'damper', 'plant')
RANGES = {'values', 'linspace', 'arange'}
DISTRIBUTIONS = {'normal', 'uniform'}
#: NRMM's limits: 6 W absorbed power on random terrain, 2.5 g peak on obstacles.
ABSORBED_POWER_LIMIT_W = 6.0
PEAK_ACCELERATION_LIMIT_G = 2.5
STANDARD_GRAVITY = 9.80665
#: A study's cases are expanded, checked and described in memory before the first run.
MAX_CASES = 1_000_000
#: The packages whose code computes a study's rows, their source in its description: the
#: core's too, as a git pull that changes the plant's integrator changes the rows.
CODE_PACKAGES = ('sus', 'sus_plant', 'sus_controller', 'sus_road')


@dataclass(frozen=True)
class Case:
    """One run of a study: a law on a road, the values its axes give it, and its draw."""

    index: int
    law: str
    road: str
    values: dict          # {dotted name: value}, the axes that apply to this law and road
    draw: int | None = None


@dataclass(frozen=True)
class SpeedSearch:
    """How a ride-limited speed is found: bisection over ``speeds_m_per_s`` down to
    ``tolerance_m_per_s``, on random roads of ``distance_m`` and on bumps."""

    speeds_m_per_s: tuple = (1.0, 30.0)
    tolerance_m_per_s: float = 0.25
    distance_m: float = 200.0
    absorbed_power_limit_W: float = ABSORBED_POWER_LIMIT_W
    peak_acceleration_limit_g: float = PEAK_ACCELERATION_LIMIT_G


@dataclass
class Study:
    """A study file read and checked.

    ``base`` holds the parameters every case starts from ({dotted name: (value, source)}, as
    sus.config.load_params gives them): config/*.yaml, then the study's ``params_files``.
    """

    path: Path
    kind: str
    laws: list
    roads: list
    axes: dict                      # {dotted name: [values]}, grids and ranges
    random_axes: dict               # {dotted name: (distribution, (a, b))}
    draws: int
    seed: int
    duration_s: float
    start_s: float
    base: dict
    speed: SpeedSearch | None = None
    mode: str = 'offline'
    cases: list = field(default_factory=list)
    # The cases whose time histories are kept (as bags); not part of the table, so not of
    # the description: a study run again asking for others goes on.
    histories: tuple = ()

    def description(self):
        """What defines the study's table, as plain values: two studies with the same
        description give the same rows. It holds the sus that runs it (its version, and its
        code's fingerprint: the version stays across a git pull) and the content of the files
        its cases read, not only their names."""
        return {
            'sus': __version__, 'code': code_fingerprint(), 'files': read_files(self),
            'kind': self.kind, 'duration_s': self.duration_s, 'start_s': self.start_s,
            # Only when not offline: a study folder made before there were modes goes on.
            **({'mode': self.mode} if self.mode != 'offline' else {}),
            'base': {name: value for name, (value, _) in sorted(self.base.items())},
            'speed': None if self.speed is None else vars(self.speed),
            'cases': [[case.index, case.law, case.road, case.values, case.draw]
                      for case in self.cases],
        }


def read_files(study, cases=None):
    """{path: SHA-256 of its bytes} of the files ``cases`` (default: the study's) read:
    their CSV roads (the params files are in its base as values); None for one that cannot
    be read (removed)."""
    return {path: _digest(path) for path in files_read(study, cases)}


def files_read(study, cases=None):
    """The paths of the files ``cases`` (default: the study's) read, sorted: their CSV
    roads."""
    paths = {case.values.get('csv.path', study.base.get('csv.path', (None,))[0])
             for case in (study.cases if cases is None else cases) if case.road == 'csv'}
    return sorted(str(path) for path in paths)


def _digest(path):
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


@functools.cache
def code_fingerprint():
    """SHA-256 of the code that computes a study's rows: the .py files of CODE_PACKAGES,
    found where they were imported from, and the default params files (config/*.yaml).
    Computed once a process: 7-10 ms for 114 source files (0.7 MB) and 6 params files."""
    roots = [(name, Path(importlib.import_module(name).__file__).parent, '**/*.py')
             for name in CODE_PACKAGES]
    return source_fingerprint([*roots, ('config', config_dir(), '*.yaml')])


def source_fingerprint(roots):
    """SHA-256 of the files of ``roots`` ([(name, folder, glob pattern)]), each with its
    path in its folder: a file added, removed or renamed changes it too. What a run or an
    editor leaves beside the source does not: __pycache__ (.pyc, numba's .nbi/.nbc) and
    hidden files (an editor's .#run.py lock, .run.py.swp)."""
    digest = hashlib.sha256()
    for name, folder, pattern in roots:
        for path in sorted(folder.glob(pattern)):
            inside = path.relative_to(folder)
            if any(part.startswith('.') or part == '__pycache__' for part in inside.parts) \
                    or not path.is_file():
                continue
            digest.update(f'{name}/{inside.as_posix()}\0'.encode())
            digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


TOP_KEYS = {
    'grid': {'kind', 'mode', 'laws', 'roads', 'axes', 'draws', 'seed', 'duration_s',
             'start_s', 'params_files', 'histories'},
    'ride_limited_speed': {'kind', 'laws', 'road_classes', 'bump_heights_m', 'axes', 'draws',
                           'seed', 'start_s', 'params_files', 'speeds_m_per_s',
                           'tolerance_m_per_s', 'distance_m', 'absorbed_power_limit_W',
                           'peak_acceleration_limit_g'},
}


def find_study(name):
    """The study file ``name``: a path, or a name in config/studies/."""
    path = Path(name)
    if path.suffix in ('.yaml', '.yml') or path.exists():
        return path
    return config_dir() / 'studies' / f'{name}.yaml'


def load_study(name):
    """The study of file ``name`` (see find_study), checked and expanded into its cases."""
    path = find_study(name)
    document = read_yaml(path, 'study')
    if not isinstance(document, dict):
        raise ConfigError(f'{path}: expected a mapping of study keys')
    reader = _Reader(path, document)
    kind = reader.choice('kind', KINDS, 'grid')
    unknown = sorted(set(document) - TOP_KEYS[kind])
    if unknown:
        raise ConfigError(f'{path}: {unknown[0]}: unknown key of a {kind} study (known: '
                          f'{", ".join(sorted(TOP_KEYS[kind]))})')
    laws = reader.names('laws', LAWS)
    params_files = reader.files('params_files')
    try:
        base = load_params(default_files('vehicle', 'controllers', 'roads') + params_files)
    except ConfigError as error:
        if not any(str(error).startswith(f'{file}:') for file in params_files):
            raise
        raise ConfigError(f'{path}: params_files: {error}') from None
    axes, random_axes = reader.axes()
    if random_axes and 'draws' not in document:
        reader.fail('draws', f'missing: a study with random axes ({", ".join(random_axes)}) '
                             f'needs the number of draws')
    draws = reader.integer('draws', 1, low=1)
    if draws > 1 and not random_axes:
        raise ConfigError(f'{path}: draws: {draws} draws of a study without a random axis '
                          f'give the same run {draws} times')
    seed = reader.integer('seed', 0, low=0)
    if kind == 'grid':
        roads = reader.names('roads', ROAD_SCHEMAS)
        duration_s = reader.number('duration_s', None, low=0.0, strict=True)
        speed = None
        mode = reader.choice('mode', MODES, 'offline')
    else:
        roads, axes = _speed_roads(reader, axes)
        duration_s = math.nan   # each run's, from the speed
        mode = 'offline'        # a bisection's runs, one after the other
        low, high = reader.numbers('speeds_m_per_s', (1.0, 30.0), count=2, low=0.0)
        if not low < high:
            raise ConfigError(f'{path}: speeds_m_per_s: the first speed must be below the '
                              f'second, got {low:g}, {high:g}')
        speed = SpeedSearch(
            (low, high), reader.number('tolerance_m_per_s', 0.25, low=0.0, strict=True),
            reader.number('distance_m', 200.0, low=0.0, strict=True),
            reader.number('absorbed_power_limit_W', ABSORBED_POWER_LIMIT_W, low=0.0,
                          strict=True),
            reader.number('peak_acceleration_limit_g', PEAK_ACCELERATION_LIMIT_G, low=0.0,
                          strict=True))
    _check_run(path, {**axes, **random_axes}, laws, roads)
    start_s = reader.number('start_s', 0.0, low=0.0)
    if kind == 'grid' and start_s >= duration_s:
        raise ConfigError(f'{path}: start_s: {start_s:g} s leaves nothing of a '
                          f'{duration_s:g} s run to score')
    study = Study(path, kind, laws, roads, axes, random_axes, draws, seed, duration_s,
                  start_s, base, speed, mode)
    study.cases = expand(study)
    if kind == 'grid':
        study.histories = _histories(reader, len(study.cases), mode)
    return study


def _check_run(path, names, laws, roads):
    """Refuse an axis of a law or road the study does not run: it would vary nothing."""
    for name in names:
        section = name.split('.')[0]
        for kind, run, known in (('laws', laws, LAWS), ('roads', roads, ROAD_SCHEMAS)):
            if section in known and section not in run:
                raise ConfigError(f'{path}: axes: {name}: {section} is not among the {kind} '
                                  f'of the study ({", ".join(run)})')


def _histories(reader, count, mode):
    """The case numbers under ``histories``, each one of the study's ``count`` cases."""
    numbers = reader.get('histories', [])
    wrong = [numbers] if not isinstance(numbers, list) else [
        n for n in numbers if isinstance(n, bool) or not isinstance(n, int)]
    if wrong:
        reader.fail('histories', f'expected a list of case numbers (the case column of '
                                 f'results.csv), got {wrong[0]!r}')
    if numbers and mode != 'offline':
        reader.fail('histories', f'a study of the node set ({mode}) keeps the bag of every '
                                 f'run (runs/) already')
    for number in numbers:
        if not 0 <= number < count:
            reader.fail('histories', f'case {number}: the study has cases 0-{count - 1}')
    twice = sorted(number for number, times in Counter(numbers).items() if times > 1)
    if twice:
        reader.fail('histories', f'case {twice[0]} is given twice')
    return tuple(numbers)


def expand(study):
    """The study's cases: for each law and road, every combination of the axes that apply
    to them (an axis of another law's or road's parameters does not), times each draw.

    Draw i gives every case the same random values (common random numbers): laws and grid
    points are compared on the same vehicles.
    """
    count = sum(math.prod(len(study.axes[name]) for name in study.axes
                          if _applies(name, law, road))
                * (study.draws if any(_applies(name, law, road) for name in study.random_axes)
                   else 1)
                for law, road in itertools.product(study.laws, study.roads))
    if count > MAX_CASES:
        raise ConfigError(f'{study.path}: axes: {count} runs; a study holds at most '
                          f'{MAX_CASES}: split it into several')
    draws = _draws(study)
    cases = []
    for law, road in itertools.product(study.laws, study.roads):
        names = [name for name in study.axes if _applies(name, law, road)]
        random_names = [name for name in study.random_axes if _applies(name, law, road)]
        for point in itertools.product(*(study.axes[name] for name in names)):
            values = dict(zip(names, point, strict=True))
            for draw in range(study.draws) if random_names else [None]:
                drawn = {name: draws[name][draw] for name in random_names}
                cases.append(Case(len(cases), law, road, {**values, **drawn}, draw))
    return cases


def _applies(name, law, road):
    section = name.split('.')[0]
    return section in VEHICLE_SECTIONS or section in (law, road)


def _draws(study):
    """{random axis: [value of each draw]}, from one generator per axis seeded from the
    study's seed and the axis's name, so that adding an axis changes no other's draws."""
    draws = {}
    for name, (distribution, (a, b)) in study.random_axes.items():
        key = [study.seed, *name.encode()]
        generator = np.random.default_rng(key)
        values = getattr(generator, distribution)(a, b, study.draws)
        for draw, value in enumerate(values):
            problem = _entry(name).problem(float(value))
            if problem:
                raise ConfigError(f'{study.path}: axes: {name}: draw {draw} {problem}')
        draws[name] = [float(value) for value in values]
    return draws


def _entry(name):
    section, _, key = name.partition('.')
    return SECTIONS[section][1][key]


def _speed_roads(reader, axes):
    """The roads of a ride-limited-speed study: iso8608 with each of ``road_classes`` and
    bump with each of ``bump_heights_m``, as axes of those roads."""
    classes = reader.values('road_classes', 'iso8608.road_class')
    heights = reader.values('bump_heights_m', 'bump.height_m')
    roads = []
    for road, values, key, given in (('iso8608', classes, 'iso8608.road_class', 'road_classes'),
                                     ('bump', heights, 'bump.height_m', 'bump_heights_m')):
        if key in axes:   # it replaced the values given, unsaid
            raise ConfigError(f'{reader.path}: axes: {key}: a ride-limited-speed study takes '
                              f'it from {given} of the study')
        if values:
            roads.append(road)
            axes = {key: values, **axes}
    if not roads:
        raise ConfigError(f'{reader.path}: road_classes: a ride-limited-speed study needs '
                          f'road_classes, bump_heights_m or both')
    for name in axes:
        if name.endswith('.speed_m_per_s'):
            raise ConfigError(f'{reader.path}: axes: {name}: the speed is what a '
                              f'ride-limited-speed study finds')
    return roads, axes


class _Reader:
    """Reads the keys of one study document, each error naming the file and the key."""

    def __init__(self, path, document):
        self.path = path
        self.document = document

    def fail(self, key, problem):
        raise ConfigError(f'{self.path}: {key}: {problem}')

    def get(self, key, default):
        if key not in self.document:
            if default is None:
                self.fail(key, 'missing')
            return default
        return self.document[key]

    def choice(self, key, choices, default):
        value = self.get(key, default)
        if value not in choices:
            self.fail(key, f'must be one of {", ".join(choices)}, got {value!r}')
        return value

    def names(self, key, known):
        names = self.get(key, None)
        if not isinstance(names, list) or not names:
            self.fail(key, f'expected a list of names, got {names!r}')
        for name in names:
            if name not in known:
                self.fail(key, f'unknown {name!r}; known: {", ".join(sorted(known))}')
        if len(set(names)) < len(names):
            self.fail(key, 'a name is given twice')
        return names

    def files(self, key):
        names = self.get(key, [])
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            self.fail(key, f'expected a list of params files, got {names!r}')
        return [self.path.parent / name for name in names]

    def number(self, key, default, low, strict=False):
        value = self.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) or value < low or (strict and value == low):
            self.fail(key, f'must be a number {">" if strict else ">="} {low:g}, '
                           f'got {value!r}')
        return float(value)

    def numbers(self, key, default, count, low):
        values = self.get(key, default)
        if not isinstance(values, (list, tuple)) or len(values) != count:
            self.fail(key, f'expected {count} numbers, got {values!r}')
        for value in values:
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= low:
                self.fail(key, f'expected numbers > {low:g}, got {values!r}')
        return tuple(float(value) for value in values)

    def integer(self, key, default, low):
        value = self.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            self.fail(key, f'must be an integer >= {low}, got {value!r}')
        return value

    def values(self, key, name):
        """The list under ``key`` (none if absent) as values of parameter ``name``, each
        checked."""
        values = self.get(key, [])
        if not isinstance(values, list):
            self.fail(key, f'expected a list, got {values!r}')
        return _checked(self, key, name, values) if values else []

    def axes(self):
        """({name: [values]}, {name: (distribution, (a, b))}) of the ``axes`` mapping."""
        axes = self.get('axes', {})
        if not isinstance(axes, dict):
            self.fail('axes', f'expected a mapping of parameter names, got {axes!r}')
        grid, random = {}, {}
        for name, spec in axes.items():
            key = f'axes: {name}'
            section, _, parameter = str(name).partition('.')
            if section not in SECTIONS or SECTIONS[section][0] == 'sensors':
                known = sorted(s for s, (family, _) in SECTIONS.items() if family != 'sensors')
                self.fail(key, f'unknown section {section!r}; known: {", ".join(known)}')
            if parameter not in SECTIONS[section][1]:
                self.fail(key, f'unknown parameter of {section} (known: '
                               f'{", ".join(SECTIONS[section][1])})')
            if isinstance(spec, list):
                grid[name] = _checked(self, key, name, spec)
            elif isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in RANGES:
                grid[name] = _checked(self, key, name, _range(self, key, spec))
            elif isinstance(spec, dict) and len(spec) == 1 \
                    and next(iter(spec)) in DISTRIBUTIONS:
                random[name] = _distribution(self, key, name, spec)
            else:
                self.fail(key, f'expected a list of values, or one of {{linspace: [start, '
                               f'stop, n]}}, {{arange: [start, stop, step]}}, {{normal: '
                               f'[mean, sd]}}, {{uniform: [low, high]}}; got {spec!r}')
        return grid, random


def _checked(reader, key, name, values):
    if not values:
        reader.fail(key, 'no values')
    entry = _entry(name)
    for value in values:
        problem = entry.problem(value)
        if problem is None and entry.type in (int, float) and (
                isinstance(value, bool) or not isinstance(value, (int, float))):
            problem = f'must be a number, got {value!r}'
        if problem is None and entry.type is str and not isinstance(value, str):
            problem = f'must be a string, got {value!r}'
        if problem:
            reader.fail(key, problem)
    # 20000 of a parameter in N s/m is 20000.0: the same value as 20000.0 given twice, and
    # so in the table and the study's description.
    values = [float(value) for value in values] if entry.type is float else list(values)
    if len(set(map(repr, values))) < len(values):
        reader.fail(key, 'a value is given twice')
    return values


def _range(reader, key, spec):
    (form, arguments), = spec.items()
    if not isinstance(arguments, list) or len(arguments) != 3 or not all(
            isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a)
            for a in arguments):
        reader.fail(key, f'{form} takes [start, stop, {"n" if form == "linspace" else "step"}],'
                         f' got {arguments!r}')
    start, stop, third = arguments
    if form == 'linspace':
        if not isinstance(third, int) or third < 1:
            reader.fail(key, f'linspace: n must be an integer >= 1, got {third!r}')
        _check_count(reader, key, form, third)
        return [float(value) for value in np.linspace(start, stop, third)]
    if not third > 0 or stop < start:
        reader.fail(key, f'arange: the step must be > 0 and stop >= start, got {arguments!r}')
    # stop included when the steps reach it (to rounding), as a user writing [5, 20, 5] means.
    steps = (stop - start) / third + 1e-9
    _check_count(reader, key, form, steps + 1)
    n = int(math.floor(steps)) + 1
    return [float(start + i * third) for i in range(n)]


def _check_count(reader, key, form, count):
    """Refuse a range of more values than a study holds runs before it is built."""
    if count > MAX_CASES:
        reader.fail(key, f'{form}: {count:.4g} values; a study holds at most {MAX_CASES} runs: '
                         f'split it into several')


def _distribution(reader, key, name, spec):
    (form, arguments), = spec.items()
    if _entry(name).type is not float:
        reader.fail(key, f'a random axis needs a real parameter; {name} is '
                         f'{_entry(name).type.__name__}')
    if not isinstance(arguments, list) or len(arguments) != 2 or not all(
            isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a)
            for a in arguments):
        reader.fail(key, f'{form} takes two numbers, got {arguments!r}')
    a, b = (float(x) for x in arguments)
    if form == 'normal' and not b > 0:
        reader.fail(key, f'normal: the standard deviation must be > 0, got {b:g}')
    if form == 'uniform' and not a < b:
        reader.fail(key, f'uniform: low must be below high, got {a:g}, {b:g}')
    return form, (a, b)
