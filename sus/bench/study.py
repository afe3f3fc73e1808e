"""A study's case run through the node set: road, plant and the controller node as
processes on a ROS domain of their own, recorded and scored as ``sus bench`` runs them
(sus.study.run.run_study's ``run_on_nodes``).

For controllers that exist only as nodes, and to see a law as it runs on a machine: a case
takes its simulated time (lockstep) or its wall time (realtime) and seconds of start-up,
where the offline core takes milliseconds.
"""

from pathlib import Path

import yaml

from sus.bench.run import Controller, run_scenario
from sus.bench.score import timing_values
from sus.bench.suite import Scenario, Suite
from sus.config import SECTIONS, build_model
from sus.metrics import vehicle_ride_metrics

#: A case's wall-time limit: start-up, then its simulated time this many times over.
WALL_LIMIT_START_S = 30.0
WALL_LIMIT_PER_SIMULATED_S = 10.0


def run_on_nodes(study, case, params, folder, domain_id):
    """The metrics and timing of ``case`` run on the node set on ``domain_id``, with its
    parameters ``params`` (as sus.study.run.case_params gives them); its params files and
    bag go in ``folder``. A run the bench saw fail gives its problems and no metrics."""
    name = f'case-{case.index:05d}'
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files = write_params_files(params, folder / name)
    suite = Suite(study.path.stem, study.path, study.mode, [],
                  wall_limit_s=WALL_LIMIT_START_S + WALL_LIMIT_PER_SIMULATED_S * study.duration_s)
    scenario = Scenario(name, case.road, study.duration_s)
    outcome = run_scenario(scenario, suite, Controller.from_law(case.law), folder / name,
                           domain_id, params_files=files)
    row = {'bag': str(outcome.bag), 'problems': '; '.join(outcome.problems),
           **timing_values(outcome)}
    if outcome.recording is not None and not outcome.problems:
        model = build_model(params)[0]
        row.update(vehicle_ride_metrics(outcome.recording.run, model, study.start_s))
    return row


def write_params_files(params, stem):
    """{family: path}: ``params`` ({dotted name: (value, source)}) as one ROS 2 params file
    per family of config/ (``<stem>.vehicle.yaml``, ...), for every node."""
    families = {}
    for name, (value, _) in params.items():
        prefix, key = name.split('.', 1)
        families.setdefault(SECTIONS[prefix][0], {}).setdefault(prefix, {})[key] = \
            _plain(value)
    files = {}
    for family, sections in families.items():
        files[family] = Path(f'{stem}.{family}.yaml')
        files[family].write_text(yaml.safe_dump({'/**': {'ros__parameters': sections}}))
    return files


def _plain(value):
    """``value`` as YAML writes it: a list for a tuple, numpy scalars as Python's."""
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value.item() if hasattr(value, 'item') else value
