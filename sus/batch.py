"""Many offline runs stepped together, their ride metrics accumulated as they go.

``simulate_batch`` runs N cases of one law, each its own vehicle, damper, gains and road,
through one compiled loop: the plant of sus_plant.batch, vectorised over the runs, then each
run's law, as ``sus.simulation.simulate`` steps them. Each run's trajectory is that run's
alone to the bit. No time history is kept: the ride metrics of ``vehicle_ride_metrics``
are summed step by step (the Wk and absorbed-power filters run in the loop), so memory does
not grow with the duration, and they equal the metrics of the run's history to about
1e-13 (sums taken in another order; test/test_batch.py).
"""

import numpy as np
from numba import njit, typeof, types

from sus.metrics.absorbed_power import ap_sos
from sus.metrics.iso2631 import wk_sos
from sus.metrics.ride import first_kept
from sus.metrics.suspension import TYRE_LIFT_NTF
from sus.simulation import (
    _MEASURED_OUTPUTS,
    LAW_KERNEL,
    MATRIX,
    compiled_for_every_law,
    n_steps,
)
from sus_controller.law import DEFLECTION_RATE
from sus_plant.batch import (
    DAMPER,
    BatchArrays,
    BatchWork,
    advance_batch,
    batch_arrays,
    outputs_batch,
)
from sus_plant.corners import N_CORNERS
from sus_plant.damper import bingham_current_for_damping
from sus_plant.model import (
    HEAVE,
    N_OUTPUTS,
    OUT_BODY_ACCELERATION,
    OUT_BODY_POSITION,
    OUT_BODY_VELOCITY,
    OUT_DEFLECTION,
    OUT_NORMALISED_TYRE_FORCE,
    PITCH,
    ROLL,
)

#: Samples of road heights computed at once for each run: a bound on memory whatever the
#: duration (41 MB for 64 runs), and a 10 s run in one block, so that the runs of a batch
#: that drive one road draw it once (sus_road.iso8608 keeps the last few drawn).
BLOCK_STEPS = 10_000

# Rows of the sums a run accumulates (one column a run): squares, peaks of |value|, extremes
# and counts over the samples kept, then the filters' outputs.
(SQUARED_CG, SQUARED_PITCH_ACCELERATION, SQUARED_ROLL_ACCELERATION, SQUARED_PITCH,
 SQUARED_ROLL, SQUARED_PITCH_RATE, SQUARED_ROLL_RATE, PEAK_HEAVE, PEAK_CG, PEAK_PITCH,
 PEAK_ROLL, NTF_MIN, NTF_MAX, PEAK_DEFLECTION, SQUARED_DEFLECTION, LIFTED, SQUARED_CURRENT,
 SQUARED_WEIGHTED, FOURTH_WEIGHTED, PEAK_WEIGHTED, POWER) = range(21)
N_SUMS = POWER + 1


def simulate_batch(models, laws, roads, duration_s, start_s=0.0, step_s=0.001, substeps=2):
    """``vehicle_ride_metrics`` of each run i of ``models[i]``, ``laws[i]`` and ``roads[i]``
    over ``duration_s`` [s] from ``start_s`` [s], as ``simulate`` would run it.

    Every law is of one kind (one kernel) and every damper a Bingham one
    (sus_plant.batch.batchable). A run whose metrics are not finite (the run diverged) gets
    None: ``simulate`` and ``ride_metrics`` tell why.
    """
    if not len(models) == len(laws) == len(roads) > 0:
        raise ValueError('models, laws and roads must be as many, and at least one')
    if len({law.kernel for law in laws}) != 1:
        raise ValueError('the laws of a batch must be of one kind')
    steps = n_steps(duration_s, step_s)
    time_s = np.arange(steps + 1) * step_s
    kept_from = first_kept(time_s, start_s)
    n_runs = len(models)
    arrays = batch_arrays(models, step_s, substeps)
    work = BatchWork(n_runs)
    state = np.zeros((models[0].n_states, n_runs))
    for law in laws:
        law.reset()
    law_params = np.ascontiguousarray(np.stack([law.params for law in laws]))
    damper_rows = np.ascontiguousarray(arrays.params[DAMPER:].T)
    sums = np.zeros((N_SUMS, n_runs))
    for row, start in ((NTF_MIN, np.inf), (NTF_MAX, -np.inf)):
        sums[row] = start
    filters = [(sos, np.zeros((len(sos), 2, n_runs))) for sos in (wk_sos(1.0 / step_s),
                                                                  ap_sos(1.0 / step_s))]
    record, current = np.empty((N_OUTPUTS, n_runs)), np.empty((N_CORNERS, n_runs))
    road = np.empty((min(BLOCK_STEPS, steps) + 1, N_CORNERS, n_runs))
    loop = compiled_for_every_law(_block, _BLOCK)
    for first in range(0, steps, BLOCK_STEPS):
        last = min(first + BLOCK_STEPS, steps)   # the block's samples, both ends included
        block = road[:last - first + 1]
        for r, run_road in enumerate(roads):
            block[:, :, r] = run_road.heights(time_s[first:last + 1])
        loop(state, block, first, last == steps, kept_from, substeps, arrays, laws[0].kernel,
             law_params, damper_rows, _MEASURED_OUTPUTS, record, current, sums,
             filters[0][0], filters[0][1], filters[1][0], filters[1][1], work.stages,
             work.roads)
    kept = steps + 1 - kept_from
    return [_metrics(sums[:, r], kept, step_s, model) for r, model in enumerate(models)]


def _metrics(sums, kept, step_s, model):
    """The metrics of ``ride_metrics`` from one run's ``sums`` over ``kept`` samples."""
    if not np.all(np.isfinite(sums)):
        return None
    def rms(row, per_sample=1):
        return float(np.sqrt(sums[row] / (kept * per_sample)))

    weighted_rms = rms(SQUARED_WEIGHTED)
    peak_weighted = sums[PEAK_WEIGHTED]
    return {
        'cg_acceleration_rms_m_per_s2': rms(SQUARED_CG),
        'pitch_acceleration_rms_rad_per_s2': rms(SQUARED_PITCH_ACCELERATION),
        'roll_acceleration_rms_rad_per_s2': rms(SQUARED_ROLL_ACCELERATION),
        'pitch_rms_rad': rms(SQUARED_PITCH),
        'roll_rms_rad': rms(SQUARED_ROLL),
        'pitch_rate_rms_rad_per_s': rms(SQUARED_PITCH_RATE),
        'roll_rate_rms_rad_per_s': rms(SQUARED_ROLL_RATE),
        'peak_body_displacement_m': float(sums[PEAK_HEAVE]),
        'peak_cg_acceleration_m_per_s2': float(sums[PEAK_CG]),
        'peak_pitch_rad': float(sums[PEAK_PITCH]),
        'peak_roll_rad': float(sums[PEAK_ROLL]),
        'ntf_min': float(sums[NTF_MIN]),
        'ntf_max': float(sums[NTF_MAX]),
        'ntf_range': float(sums[NTF_MAX] - sums[NTF_MIN]),
        'suspension_travel_max_m': float(sums[PEAK_DEFLECTION]),
        'suspension_travel_rms_m': rms(SQUARED_DEFLECTION, N_CORNERS),
        'wk_rms_m_per_s2': weighted_rms,
        'vdv_m_per_s1_75': float((kept * step_s) ** 0.25 * (sums[FOURTH_WEIGHTED] / kept) ** 0.25),
        'crest_factor': float(peak_weighted / weighted_rms) if peak_weighted else np.nan,
        'absorbed_power_W': float(sums[POWER] / kept),
        'tyre_lift_fraction': float(sums[LIFTED] / (kept * N_CORNERS)),
        'travel_limit_fraction': float(sums[PEAK_DEFLECTION]
                                       / model.vehicle.suspension_travel_limit_m),
        'coil_power_W': float(sums[SQUARED_CURRENT] / kept * model.damper.coil_resistance_ohm),
    }


@njit(cache=True, error_model='numpy')
def _filter(sos, state, value, r):
    """One sample through the second-order sections ``sos`` of run r, as scipy's sosfilt."""
    for s in range(sos.shape[0]):
        filtered = sos[s, 0] * value + state[s, 0, r]
        state[s, 0, r] = sos[s, 1] * value - sos[s, 4] * filtered + state[s, 1, r]
        state[s, 1, r] = sos[s, 2] * value - sos[s, 5] * filtered
        value = filtered
    return value


@njit(cache=True, error_model='numpy')
def _accumulate(record, current, sums, keep, wk, wk_state, ap, ap_state):
    """The sums of each run at one sample; the filters step at every sample, the sums only
    where ``keep``."""
    n_runs = record.shape[1]
    cg = OUT_BODY_ACCELERATION.start + HEAVE
    for r in range(n_runs):
        weighted = _filter(wk, wk_state, record[cg, r], r)
        power = _filter(ap, ap_state, record[cg, r], r)
        if keep:
            sums[SQUARED_WEIGHTED, r] += weighted * weighted
            sums[FOURTH_WEIGHTED, r] += (weighted * weighted) * (weighted * weighted)
            sums[PEAK_WEIGHTED, r] = max(sums[PEAK_WEIGHTED, r], abs(weighted))
            sums[POWER, r] += power * power
    if not keep:
        return
    for r in range(n_runs):
        for row, at in ((SQUARED_CG, cg),
                        (SQUARED_PITCH_ACCELERATION, OUT_BODY_ACCELERATION.start + PITCH),
                        (SQUARED_ROLL_ACCELERATION, OUT_BODY_ACCELERATION.start + ROLL),
                        (SQUARED_PITCH, OUT_BODY_POSITION.start + PITCH),
                        (SQUARED_ROLL, OUT_BODY_POSITION.start + ROLL),
                        (SQUARED_PITCH_RATE, OUT_BODY_VELOCITY.start + PITCH),
                        (SQUARED_ROLL_RATE, OUT_BODY_VELOCITY.start + ROLL)):
            sums[row, r] += record[at, r] * record[at, r]
        for row, at in ((PEAK_HEAVE, OUT_BODY_POSITION.start + HEAVE), (PEAK_CG, cg),
                        (PEAK_PITCH, OUT_BODY_POSITION.start + PITCH),
                        (PEAK_ROLL, OUT_BODY_POSITION.start + ROLL)):
            sums[row, r] = max(sums[row, r], abs(record[at, r]))
        for c in range(N_CORNERS):
            ntf = record[OUT_NORMALISED_TYRE_FORCE.start + c, r]
            sums[NTF_MIN, r] = min(sums[NTF_MIN, r], ntf)
            sums[NTF_MAX, r] = max(sums[NTF_MAX, r], ntf)
            if ntf < TYRE_LIFT_NTF:
                sums[LIFTED, r] += 1.0
            deflection = record[OUT_DEFLECTION.start + c, r]
            sums[PEAK_DEFLECTION, r] = max(sums[PEAK_DEFLECTION, r], abs(deflection))
            sums[SQUARED_DEFLECTION, r] += deflection * deflection
        squared = 0.0
        for c in range(N_CORNERS):
            squared += current[c, r] * current[c, r]
        sums[SQUARED_CURRENT, r] += squared


@njit(cache=True, error_model='numpy')
def _block(state, road, first, final, kept_from, substeps, arrays, law, law_params,
           damper_rows, measured_outputs, record, current, sums, wk, wk_state, ap, ap_state,
           work_stages, work_roads):
    """Samples first.. of the block whose road heights are ``road`` (a row a sample, its last
    the next block's first): outputs, command, sums, then the step to the next sample; the
    last sample's step only if it is not the run's ``final`` one."""
    n_rows, n_corners, n_runs = road.shape
    measured = np.empty(measured_outputs.shape)
    damping = np.empty(n_corners)
    run_current = np.empty(n_corners)
    for i in range(n_rows if final else n_rows - 1):
        outputs_batch(state, road[i], arrays, record)
        for r in range(n_runs):
            for row in range(measured.shape[0]):
                for c in range(n_corners):
                    measured[row, c] = record[measured_outputs[row, c], r]
            law(measured, law_params[r], damping)
            bingham_current_for_damping(damping, measured[DEFLECTION_RATE], damper_rows[r],
                                        run_current)
            for c in range(n_corners):
                current[c, r] = run_current[c]
        _accumulate(record, current, sums, first + i >= kept_from, wk, wk_state, ap, ap_state)
        if i < n_rows - 1:
            advance_batch(state, current, road[i], road[i + 1], substeps, arrays, work_stages,
                          work_roads)


_CUBE = types.float64[:, :, ::1]
_BLOCK = types.none(
    MATRIX, _CUBE, types.int64, types.boolean, types.int64, types.int64,
    typeof(BatchArrays(np.empty((1, 1)), np.empty((1, 1, 1)))), LAW_KERNEL, MATRIX, MATRIX,
    types.int64[:, ::1], MATRIX, MATRIX, MATRIX, MATRIX, _CUBE, MATRIX, _CUBE, _CUBE, _CUBE)
