"""The paper's comparison: three disturbances, three laws, rms vertical acceleration at CG.

Sujithkumar, Jagirdar and Trikande, "Mathematical modelling and simulation of semi-active
suspension system for an 8x8 armoured wheeled vehicle with 11 DOF", iNaCoMM 2013, Table II.
"""

from sus.config import load_law, load_model, load_road
from sus.metrics import rms
from sus.simulation import simulate
from sus_plant.model import HEAVE

#: Scenario name -> road profile name in config/roads.yaml.
SCENARIOS = {'pitch': 'pitch_mode', 'roll': 'roll_mode', 'step': 'step'}
LAWS = ('passive', 'onoff_skyhook', 'continuous_skyhook')
DURATION_S = 10.0

#: rms vertical acceleration at CG [m/s^2] as the paper reports it.
PAPER_RMS_M_PER_S2 = {
    'pitch': {'passive': 3.06, 'onoff_skyhook': 2.42, 'continuous_skyhook': 2.05},
    'roll': {'passive': 3.17, 'onoff_skyhook': 2.65, 'continuous_skyhook': 2.11},
    'step': {'passive': 0.58, 'onoff_skyhook': 0.51, 'continuous_skyhook': 0.47},
}


def run_paper(vehicle_files=None, controller_files=None, road_files=None, laws=LAWS):
    """Simulate every scenario with each of ``laws``; returns {scenario: {law: Run}}."""
    model, options = load_model(vehicle_files)
    runs = {}
    for scenario, profile in SCENARIOS.items():
        road = load_road(profile, model.vehicle.axle_positions_m, road_files)
        runs[scenario] = {
            law: simulate(model, load_law(law, model.damper, controller_files, model.vehicle),
                          road, DURATION_S, **options)
            for law in laws}
    return runs


def cg_rms(run):
    """rms vertical acceleration at CG over the whole run [m/s^2]."""
    return rms(run['body_acceleration'][:, HEAVE])


def comparison(runs):
    """{scenario: {law: rms}} of the runs, in the layout of PAPER_RMS_M_PER_S2."""
    return {scenario: {law: cg_rms(run) for law, run in by_law.items()}
            for scenario, by_law in runs.items()}


class NodeRunFailed(RuntimeError):
    """A run through the nodes ended with a non-zero status; the message names its log."""


def run_paper_nodes(folder, domain_id=None, vehicle_files=None, controller_files=None):
    """The same runs through the ROS nodes over DDS, in lockstep, each recorded as a bag.

    Every run is ``sus up --mode lockstep --record folder/<scenario>_<law>``, its nodes'
    output in ``folder/<scenario>_<law>.log``, the vehicle and controllers files passed to
    every node; the bags are read back (sus.bag.analyze) into {scenario: {law: Run}}.
    """
    import subprocess
    import sys

    from sus.bag.analyze import read_recording, run_model
    from sus.bag.reader import Bag

    folder.mkdir(parents=True, exist_ok=True)
    files = [word for path in [*(vehicle_files or ()), *(controller_files or ())]
             for word in ('--params-file', str(path))]
    domain = ['--domain-id', str(domain_id)] if domain_id is not None else []
    runs = {}
    for scenario, profile in SCENARIOS.items():
        runs[scenario] = {}
        for law in LAWS:
            bag_path = folder / case_name(scenario, law)
            command = [sys.executable, '-m', 'sus.cli.main', 'up', '--road', profile,
                       '--controller', law, '--mode', 'lockstep', '--duration',
                       str(DURATION_S), '--record', str(bag_path), '--quiet', *domain, *files]
            log_path = bag_path.with_suffix('.log')
            print(f'{scenario} / {law}: sus up --mode lockstep --record {bag_path}', flush=True)
            with open(log_path, 'w') as log:
                result = subprocess.run(command, stdout=log, stderr=subprocess.STDOUT)
            if result.returncode != 0:
                raise NodeRunFailed(f'sus up failed for {scenario} / {law} '
                                   f'(exit status {result.returncode}, see {log_path})')
            bag = Bag(bag_path)
            runs[scenario][law] = read_recording(bag, run_model(bag)).run
    return runs


def case_name(scenario, law):
    """The name of the bag (and log) of ``scenario`` run with ``law``: pitch_passive."""
    return f'{scenario}_{law}'


def largest_difference(runs, reference):
    """Largest |difference| over every output of every run against ``reference``."""
    import numpy as np

    largest = 0.0
    for scenario, by_law in runs.items():
        for law, run in by_law.items():
            expected = reference[scenario][law]
            if run.time_s.shape != expected.time_s.shape:
                return float('inf')
            for name, values in run.outputs.items():
                largest = max(largest, float(np.max(np.abs(values - expected[name]))))
    return largest
