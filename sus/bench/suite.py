"""Bench suites: YAML files naming the scenarios a controller is run on, and the thresholds
it must meet (docs/bench.md).

A suite is found by name in config/suites/ (``default`` -> config/suites/default.yaml) or
given as a path. Every key is checked; a bad one is an error naming the key and the file.
"""

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from sus.config import ConfigError, config_dir, read_yaml
from sus.node_parameters import PlantParameters
from sus_plant.schema import schema
from sus_road import ROADS

MODES = ('lockstep', 'realtime')
#: Threshold kinds: a bound on the value, or on the value over passive's on the same road.
BOUNDS = ('max', 'min', 'max_ratio', 'min_ratio')
#: The bound [s] of each of a suite's waits: the plant's for a command, a day for the bench's
#: own (a scenario not done by then has stalled).
MAX_WAITS_S = {'command_timeout_s': schema(PlantParameters)['command_timeout_s'].range[1],
               'wall_limit_s': 86400.0, 'start_timeout_s': 86400.0, 'max_fail_safe_s': 86400.0}
#: A scenario's name names its bag's folder: a plain file name, no path.
SCENARIO_NAME = re.compile(r'[A-Za-z0-9_][A-Za-z0-9_.-]*')


@dataclass
class Scenario:
    """One run: a road profile with parameter overrides, for ``duration_s`` of plant time."""

    name: str
    road: str
    duration_s: float
    road_params: dict = field(default_factory=dict)
    thresholds: dict = field(default_factory=dict)


@dataclass
class Budget:
    """The compute-budget sweep: one scenario, run in real time at each CPU share (of one
    core, 1.0 = unlimited) and each injected compute delay [s]."""

    scenario: Scenario
    cpu_shares: list = field(default_factory=list)
    compute_delays_s: list = field(default_factory=list)


@dataclass
class Suite:
    """Scenarios, how they are run, the thresholds and the optional compute-budget sweep."""

    name: str
    path: Path
    mode: str
    scenarios: list
    command_timeout_s: float = 1.0
    wall_limit_s: float = 120.0
    start_timeout_s: float = 30.0
    # Lockstep: the wall time the plant may stay in fail-safe, no valid command from the
    # controller, before the scenario ends: a fail-safe fails it anyway, and the rest of the
    # run would take command_timeout_s a step.
    max_fail_safe_s: float = 5.0
    thresholds: dict = field(default_factory=dict)
    budget: Budget | None = None

    def thresholds_of(self, scenario):
        """The suite's thresholds with those of ``scenario`` overriding them."""
        merged = {key: dict(bounds) for key, bounds in self.thresholds.items()}
        for key, bounds in scenario.thresholds.items():
            merged.setdefault(key, {}).update(bounds)
        return merged


def suites_dir():
    return config_dir() / 'suites'


def suite_path(name_or_path):
    """Path of a suite given by name (config/suites/NAME.yaml) or path."""
    path = Path(name_or_path)
    if path.suffix in ('.yaml', '.yml') or path.parent != Path('.'):
        return path
    return suites_dir() / f'{name_or_path}.yaml'


def load_suite(name_or_path):
    """The Suite of a name in config/suites/ or of a YAML file; ConfigError if malformed."""
    path = suite_path(name_or_path)
    document = read_yaml(path, 'suite')
    check = _Checker(path)
    document = check.mapping(document, 'suite')
    check.keys(document, '', required=('scenarios',),
               optional=('mode', 'thresholds', 'budget', *MAX_WAITS_S))
    scenarios = [check.scenario(name, entry) for name, entry in
                 check.mapping(document['scenarios'], 'scenarios').items()]
    if not scenarios:
        raise ConfigError(f'{path}: scenarios: expected at least one scenario')
    mode = document.get('mode', 'lockstep')
    if mode not in MODES:
        raise ConfigError(f'{path}: mode: must be one of {", ".join(MODES)}, got {mode!r}')
    suite = Suite(
        name=path.stem, path=path, mode=mode, scenarios=scenarios,
        thresholds=check.thresholds(document.get('thresholds', {}), 'thresholds'),
        **{key: check.number_in(document[key], key, high)
           for key, high in MAX_WAITS_S.items() if key in document})
    for scenario in scenarios:
        for key, bounds in suite.thresholds_of(scenario).items():
            check.ordered(bounds, f'scenarios.{scenario.name}.thresholds.{key}')
    if 'budget' in document:
        suite.budget = check.budget(document['budget'], {s.name: s for s in scenarios})
    return suite


class _Checker:
    """Checks of one suite file; every error names the file and the key."""

    def __init__(self, path):
        self.path = path

    def fail(self, key, message):
        raise ConfigError(f'{self.path}: {key}: {message}')

    def mapping(self, value, key):
        if not isinstance(value, dict):
            self.fail(key, f'expected a mapping, got {value!r}')
        return value

    def keys(self, mapping, prefix, required=(), optional=()):
        for key in mapping:
            if key not in required and key not in optional:
                self.fail(f'{prefix}{key}', 'unknown key; known: '
                          + ', '.join(sorted((*required, *optional))))
        for key in required:
            if key not in mapping:
                self.fail(f'{prefix}{key}', 'missing')

    def number_in(self, value, key, high):
        if not _is_number(value) or not 0 < value <= high:
            self.fail(key, f'must be a number in (0, {high:g}], got {value!r}')
        return float(value)

    def duration(self, value, key):
        """A scenario's plant time [s]: at least one plant step, and no more steps than
        passive's reference on its road holds, which runs offline as sus simulate's runs
        (sus.simulation.MAX_STEPS)."""
        from sus.config import load_model
        from sus.simulation import too_long

        if not _is_number(value) or not value > 0:
            self.fail(key, f'must be a number > 0, got {value!r}')
        step_s = load_model()[1]['step_s']
        if value < step_s:
            self.fail(key, f'must be at least one plant step ({step_s:g} s), got {value!r}')
        problem = too_long(value, step_s)
        if problem:
            self.fail(key, problem)
        return float(value)

    def scenario(self, name, entry):
        prefix = f'scenarios.{name}'
        # A name YAML reads as a number or a bool (1, 1.0, true) would print as the string
        # of another scenario ('1'), and share its folder.
        if not isinstance(name, str) or not SCENARIO_NAME.fullmatch(name):
            self.fail(prefix, 'must be a plain name of letters, digits, _, . and - (not '
                              "starting with ., quoted if YAML reads it as a number): it "
                              "names its bag's folder")
        entry = self.mapping(entry, prefix)
        self.keys(entry, f'{prefix}.', required=('road', 'duration_s'),
                  optional=('road_params', 'thresholds'))
        if entry['road'] not in ROADS:
            self.fail(f'{prefix}.road', f'must be one of {", ".join(sorted(ROADS))}, '
                                        f'got {entry["road"]!r}')
        road_params = self.mapping(entry.get('road_params', {}), f'{prefix}.road_params')
        scenario = Scenario(str(name), entry['road'],
                            self.duration(entry['duration_s'], f'{prefix}.duration_s'),
                            _typed_like_defaults(entry['road'], road_params),
                            self.thresholds(entry.get('thresholds', {}),
                                            f'{prefix}.thresholds'))
        self.road(scenario, prefix)
        return scenario

    def road(self, scenario, prefix):
        """Build the road once, so that a bad road parameter fails here, not in a node."""
        from sus.config import load_model, load_road

        model, _ = load_model()
        try:
            load_road(scenario.road, model.vehicle.axle_positions_m,
                      overrides=scenario.road_params)
        except ConfigError as error:
            self.fail(f'{prefix}.road_params', str(error))

    def thresholds(self, entry, prefix):
        from sus.bench.score import SCORE_KEYS

        entry = self.mapping(entry, prefix)
        result = {}
        for key, bounds in entry.items():
            if key not in SCORE_KEYS:
                self.fail(f'{prefix}.{key}', 'unknown score; known: '
                          + ', '.join(sorted(SCORE_KEYS)))
            bounds = self.mapping(bounds, f'{prefix}.{key}')
            self.keys(bounds, f'{prefix}.{key}.', optional=BOUNDS)
            result[key] = {}
            for bound, value in bounds.items():
                if not _is_number(value) or not math.isfinite(value):
                    self.fail(f'{prefix}.{key}.{bound}', f'must be a finite number, '
                                                         f'got {value!r}')
                result[key][bound] = float(value)
            self.ordered(result[key], f'{prefix}.{key}')
        return result

    def ordered(self, bounds, key):
        """Refuse ``bounds`` ({bound: limit}) that no value meets: a min above its max."""
        for low, high in (('min', 'max'), ('min_ratio', 'max_ratio')):
            if low in bounds and high in bounds and bounds[low] > bounds[high]:
                self.fail(key, f'{low} {bounds[low]:g} is above {high} {bounds[high]:g}: '
                               f'no value meets both')

    def budget(self, entry, scenarios):
        entry = self.mapping(entry, 'budget')
        self.keys(entry, 'budget.', required=('scenario',),
                  optional=('cpu_shares', 'compute_delays_s'))
        if entry['scenario'] not in scenarios:
            self.fail('budget.scenario', f'must be one of the scenarios '
                                         f'({", ".join(scenarios)}), got {entry["scenario"]!r}')
        shares = self.numbers(entry.get('cpu_shares', []), 'budget.cpu_shares',
                              lambda v: 0.0 < v <= 1.0, '(0, 1]')
        delays = self.numbers(entry.get('compute_delays_s', []), 'budget.compute_delays_s',
                              lambda v: 0.0 <= v <= 1.0, '[0, 1] s')
        if not shares and not delays:
            self.fail('budget', 'expected cpu_shares or compute_delays_s')
        return Budget(scenarios[entry['scenario']], shares, delays)

    def numbers(self, values, key, valid, valid_text):
        if not isinstance(values, list) or not all(_is_number(v) and valid(v) for v in values):
            self.fail(key, f'expected a list of numbers in {valid_text}, got {values!r}')
        return [float(v) for v in values]


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _typed_like_defaults(profile, road_params):
    """``road_params`` with whole numbers made floats where config/roads.yaml has a float,
    as the road node declares its parameters with the types of those defaults."""
    from sus.config import default_files, load_params, section

    defaults = {key: value for key, (value, _) in
                section(load_params(default_files('roads')), profile).items()}
    typed = {}
    for key, value in road_params.items():
        typed[key] = float(value) if isinstance(defaults.get(key), float) \
            and _is_number(value) else value
    return typed
