"""Offline closed-loop runs: plant, law and road stepped together, exactly as in lockstep."""

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, typeof, types

from sus_controller.law import DEFLECTION_RATE, FIELDS, OUTPUT_OF_FIELD
from sus_plant import Plant
from sus_plant.damper import bingham_current_for_damping
from sus_plant.model import N_OUTPUTS, OUTPUT_SLICES, ModelArrays, Outputs, outputs
from sus_plant.plant import advance

#: The most steps an offline run takes: it keeps every output of every step, about 1 kB a
#: step, so that these hold 3.5 GB (an hour at plant.rate_hz 1 kHz). Counted in steps, not
#: seconds: an hour at 100 kHz would hold 350 GB.
MAX_STEPS = 3_600_000

# Where each row of a law's measurement array is in the flat output vector: (N_FIELDS, 8).
_MEASURED_OUTPUTS = np.array([np.arange(N_OUTPUTS)[OUTPUT_SLICES[OUTPUT_OF_FIELD[name]]]
                              for name in FIELDS])


@dataclass
class Run:
    """Time histories of one run; each Outputs field as an array (n_samples, ...).

    ``current_A`` and ``force_N`` at sample k are the command answering sample k, applied
    over the step from k to k + 1.
    """

    time_s: np.ndarray
    road_m: np.ndarray
    outputs: dict
    current_A: np.ndarray
    force_N: np.ndarray

    def __getitem__(self, name):
        return self.outputs[name]

    def diverged_at_s(self):
        """The first time an output is not finite (the integration diverged), else None."""
        finite = np.all([np.isfinite(values).reshape(len(self.time_s), -1).all(axis=1)
                         for values in self.outputs.values()], axis=0)
        return None if finite.all() else float(self.time_s[np.argmin(finite)])

    @classmethod
    def from_record(cls, time_s, road_m, record, current_A, force_N):
        """A Run over a record of flat output vectors (n_samples, N_OUTPUTS)."""
        outputs = {name: record[:, where] for name, where in OUTPUT_SLICES.items()}
        return cls(time_s, road_m, outputs, current_A, force_N)


def simulate(model, law, road, duration_s, step_s=0.001, substeps=2):
    """Run ``law`` on ``model`` over ``road`` for ``duration_s`` [s] at ``step_s`` [s].

    At each t_k = k step_s the law answers the outputs of state k, and the plant steps to
    k + 1 with that command held; ``substeps`` as in sus_plant.Plant.
    """
    time_s, road_m = _timeline(road, duration_s, step_s)
    n_steps = len(time_s) - 1
    plant = Plant(model, road_m[0], step_s, substeps)
    law.reset()
    record = np.empty((n_steps + 1, N_OUTPUTS))
    current = np.empty_like(road_m)
    force = np.empty_like(road_m)
    loop = compiled_for_every_law(_closed_loop, _CLOSED_LOOP)
    loop(plant.state, road_m, substeps, plant.coefficients, model.arrays,
         model.damper.kernel_params, law.kernel, law.params, _MEASURED_OUTPUTS, record, current,
         force, plant.work)
    return Run.from_record(time_s, road_m, record, current, force)


def simulate_on_sensors(model, law, road, duration_s, sensors, estimator, step_s=0.001,
                        substeps=2):
    """``simulate`` with the law reading the sensors instead of the truth.

    At each t_k the sensors (sus_plant.sensors.VehicleSensors) read the outputs of state k,
    the estimator (sus_controller.estimator.VelocityEstimator) turns the corner
    accelerometers and deflection sensors into a Measurement, the law answers it and the
    plant steps to k + 1 with that command held: what the plant node with
    ``publish_sensors`` and a controller with ``measurement:=sensors`` do in lockstep.
    The Run holds the true outputs, for scoring.
    """
    time_s, road_m = _timeline(road, duration_s, step_s)
    n_steps = len(time_s) - 1
    plant = Plant(model, road_m[0], step_s, substeps)
    law.reset()
    sensors.reset()
    estimator.reset()
    record = np.empty((n_steps + 1, N_OUTPUTS))
    current = np.empty_like(road_m)
    force = np.empty_like(road_m)
    for k in range(n_steps + 1):
        outputs(plant.state, plant.road_m, model.arrays, record[k])
        readings = sensors.read(Outputs.from_vector(record[k]))
        command = law.update(estimator.update(readings['corner_accelerometer'],
                                              readings['deflection_sensor']))
        current[k] = command.current_A
        force[k] = command.force_N
        if k < n_steps:
            plant.step(current[k], road_m[k + 1])
    return Run.from_record(time_s, road_m, record, current, force)


def n_steps(duration_s, step_s):
    """The steps of a run of ``duration_s`` [s] at ``step_s`` [s]: at least one, at most
    MAX_STEPS."""
    problem = too_long(duration_s, step_s)
    if problem:
        raise ValueError(f'duration_s: {problem}')
    steps = int(round(duration_s / step_s))
    if steps < 1:
        raise ValueError(f'duration_s must be at least one step ({step_s} s), got {duration_s!r}')
    return steps


def too_long(duration_s, step_s):
    """Why a run of ``duration_s`` [s] at ``step_s`` [s] is too long to run offline (more
    than MAX_STEPS steps), '' if it is not: the one line's end, naming the duration as given
    and the plant's rate."""
    steps = duration_s / step_s
    if math.isfinite(steps) and round(steps) <= MAX_STEPS:
        return ''
    return (f'{duration_s:.12g} s; an offline run holds at most {MAX_STEPS * step_s:g} s at '
            f'plant.rate_hz {1.0 / step_s:g} Hz ({MAX_STEPS} steps, every step in memory)')


def _timeline(road, duration_s, step_s):
    """Sample times t_0..t_n [s] of a run and the road heights at them [m], (n + 1, 8)."""
    time_s = np.arange(n_steps(duration_s, step_s) + 1) * step_s
    return time_s, np.ascontiguousarray(road.heights(time_s), dtype=float)


MATRIX = types.float64[:, ::1]
_VECTOR = types.float64[::1]
#: A law's kernel as the loop calls it (sus_controller.law.DampingLaw): any law, through a
#: function pointer, so that the loop is compiled once for every law and cached on disk.
#: Passed to the loop as its dispatcher, each kernel is compiled (or loaded) for this
#: signature; its other uses keep their own.
LAW_KERNEL = types.FunctionType(types.none(MATRIX, _VECTOR, _VECTOR))
_CLOSED_LOOP = types.none(
    _VECTOR, MATRIX, types.int64, MATRIX,
    typeof(ModelArrays(np.empty((1, 1)), np.empty(1), 0.0, 0.0, 0.0, np.empty(1))),
    types.Array(types.float64, 1, 'C', readonly=True), LAW_KERNEL, _VECTOR,
    types.int64[:, ::1], MATRIX, MATRIX, MATRIX, MATRIX)


def compiled_for_every_law(loop, signature):
    """``loop`` (a dispatcher taking a LAW_KERNEL) compiled for ``signature`` or loaded from
    numba's cache on its first use in a process, not on import: loading one takes most of a
    second, which the bag tools, importing Run, need not pay."""
    if not loop.signatures:
        loop.compile(signature)
        loop.disable_compile()   # a law's dispatcher must not make a loop of its own
    return loop


@njit(cache=True, error_model='numpy')
def _closed_loop(x, road, substeps, coefficients, m, damper_params, law, law_params,
                 measured_outputs, record, current, force, work):
    """The loop of ``simulate``, compiled: what Plant.step and DampingLaw.update do, per step."""
    n_samples, n_corners = road.shape
    damping = np.empty(n_corners)
    measured = np.empty(measured_outputs.shape)
    for k in range(n_samples):
        sample = record[k]
        outputs(x, road[k], m, sample)
        for row in range(measured.shape[0]):
            for i in range(n_corners):
                measured[row, i] = sample[measured_outputs[row, i]]
        law(measured, law_params, damping)
        rate = measured[DEFLECTION_RATE]
        bingham_current_for_damping(damping, rate, damper_params, current[k])
        for i in range(n_corners):
            force[k, i] = damping[i] * rate[i]
        if k < n_samples - 1:
            advance(x, current[k], road[k], road[k + 1], substeps, coefficients, m,
                    damper_params, work)
