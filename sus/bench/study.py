"""A study's case run through the node set: road, plant and the controller node as
processes on a ROS domain of their own, recorded and scored as ``sus bench`` runs them
(sus.study.run.run_study's ``run_on_nodes``).

To see how each case's commands keep time through DDS on this machine: a case takes its
simulated time (lockstep) or its wall time (realtime) and seconds of start-up, where the
offline core takes milliseconds.
"""

import shutil
from pathlib import Path

import yaml

from sus.bench.run import DESCRIBED_FILES, Controller, run_scenario
from sus.bench.score import timing_values
from sus.bench.suite import Scenario, Suite
from sus.config import SECTIONS, build_model
from sus.metrics import vehicle_ride_metrics

#: A case's wall-time limit: start-up, then its simulated time this many times over.
WALL_LIMIT_START_S = 30.0
WALL_LIMIT_PER_SIMULATED_S = 10.0


def run_on_nodes(study, case, params, folder, domain_id, cancelled=None):
    """The metrics and timing of ``case`` run on the node set on ``domain_id``, with its
    parameters ``params`` (as sus.study.run.case_params gives them); its params files and
    bag go in ``folder``. A run the bench saw fail gives its problems and no metrics;
    ``cancelled`` (a threading.Event) stops the run when set."""
    name = f'case-{case.index:05d}'
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    # What an attempt stopped before its row was kept left (the recorder refuses a bag
    # folder that is not empty).
    if (folder / name).exists():
        shutil.rmtree(folder / name)
    for left in folder.glob(f'{name}.*'):   # its logs and params files, not case-NNNNN0's
        left.unlink()
    files = write_params_files(params, folder / name)
    suite = Suite(study.path.stem, study.path, study.mode, [],
                  wall_limit_s=WALL_LIMIT_START_S + WALL_LIMIT_PER_SIMULATED_S * study.duration_s)
    scenario = Scenario(name, case.road, study.duration_s)
    outcome = run_scenario(scenario, suite, Controller.from_law(case.law), folder / name,
                           domain_id, params_files=files, cancelled=cancelled)
    row = {'bag': str(outcome.bag.resolve()), 'problems': '; '.join(outcome.problems),
           **timing_values(outcome)}
    if outcome.recording is not None and not outcome.problems:
        model = build_model(params)[0]
        row.update(vehicle_ride_metrics(outcome.recording.run, model, study.start_s))
    return row


def write_params_files(params, stem):
    """{family: path}: the vehicle's, the laws' and the roads' parameters of ``params``
    ({dotted name: (value, source)}) as one ROS 2 params file each (``<stem>.vehicle.yaml``,
    ...), for every node; each value of the type its node declares."""
    families = {}
    for name, (value, _) in params.items():
        prefix, _, key = name.partition('.')
        family, schema = SECTIONS.get(prefix, (None, None))
        if family not in DESCRIBED_FILES:
            continue   # use_sim_time, the sensors: the run sets them
        families.setdefault(family, {}).setdefault(prefix, {})[key] = \
            _as_declared(value, schema[key].type)
    files = {}
    for family, sections in families.items():
        files[family] = Path(f'{stem}.{family}.yaml')
        files[family].write_text(yaml.safe_dump({'/**': {'ros__parameters': sections}}))
    return files


def _as_declared(value, kind):
    """``value`` as YAML writes it and the node declares it: ROS refuses 18000 for a double
    and [1, 2] for a double array; numpy scalars as Python's."""
    if kind is tuple:
        return [float(item) for item in value]
    value = value.item() if hasattr(value, 'item') else value
    return float(value) if kind is float else value
