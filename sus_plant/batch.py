"""The plant of many runs stepped together: the model's kernels over a last axis of runs.

Each run has its own vehicle, damper and ETDRK4 coefficients (their arrays gain a last axis
of runs); a state is an array (n_states, n_runs). Every operation of a run is the one
sus_plant.model and sus_plant.plant make, in the same order, so each run's numbers are
those of Plant to the bit (test/test_batch.py); the loops over the runs are innermost and
plain, which the compiler turns into vector instructions: a forcing evaluation of 64 runs
took a seventh of the time of 64 single ones.

The yield force's tanh is libm's, as in the single-run kernels; a numba that finds Intel's
SVML (``icc_rt``, which sus does not install) may vectorise it with its own, within an ulp
but not to the bit, which test/test_batch_plant.py would tell.

Only the Bingham damper is batched: the Bouc-Wen one's runs go one by one (``batchable``
says which).
"""

from collections import namedtuple

import numpy as np
from numba import njit

from sus_plant.corners import N_CORNERS
from sus_plant.damper import (
    BINGHAM,
    CURRENT_MAX,
    DAMPING_MAX,
    DAMPING_MIN,
    MODEL,
    TIME_CONSTANT,
    YIELD_FORCE_MAX,
    YIELD_VELOCITY,
)
from sus_plant.integrator import E_HALF, F1, F2, F3, E, Q, etd_coefficients
from sus_plant.model import (
    BODY_POSITION,
    BODY_VELOCITY,
    DAMPER_FORCE,
    N_BODY,
    N_STATES,
    OUT_BODY_ACCELERATION,
    OUT_BODY_POSITION,
    OUT_BODY_VELOCITY,
    OUT_CORNER_ACCELERATION,
    OUT_CORNER_POSITION,
    OUT_CORNER_VELOCITY,
    OUT_DAMPER_FORCE,
    OUT_DEFLECTION,
    OUT_DEFLECTION_RATE,
    OUT_NORMALISED_TYRE_FORCE,
    OUT_TYRE_FORCE,
    OUT_WHEEL_ACCELERATION,
    OUT_WHEEL_POSITION,
    OUT_WHEEL_VELOCITY,
    WHEEL_POSITION,
    WHEEL_VELOCITY,
)

# Rows of a batch's parameter array, one column a run: the vehicle's ModelArrays, then the
# damper's kernel_params. One array, not one a quantity, so that the compiler checks the
# loops' writes against few arrays and vectorises them (it gives up past about eight).
GEOMETRY = 0                              # G[c, j] at row GEOMETRY + N_BODY c + j
INVERSE_BODY_INERTIA = GEOMETRY + N_CORNERS * N_BODY
SPRING_STIFFNESS = INVERSE_BODY_INERTIA + N_BODY
TYRE_STIFFNESS = SPRING_STIFFNESS + 1
INVERSE_UNSPRUNG_MASS = TYRE_STIFFNESS + 1
STATIC_LOAD = INVERSE_UNSPRUNG_MASS + 1
DAMPER = STATIC_LOAD + N_CORNERS          # kernel_params[i] at row DAMPER + i

#: A batch's parameters (rows above, a column a run) and its ETDRK4 coefficients
#: (6, n_states, n_runs).
BatchArrays = namedtuple('BatchArrays', ['params', 'coefficients'])


def batchable(model):
    """Whether ``model`` (VehicleModel) can run in a batch: its damper is a Bingham one."""
    return model.damper.kernel_params[MODEL] == BINGHAM


def batch_arrays(models, step_s, substeps):
    """BatchArrays of ``models`` (VehicleModels whose dampers are all Bingham ones) for
    plant steps of ``step_s`` [s] in ``substeps`` ETDRK4 steps."""
    if not all(batchable(model) for model in models):
        raise ValueError('only runs of the Bingham damper are batched')
    columns = []
    for model in models:
        m = model.arrays
        columns.append(np.concatenate([
            m.geometry.reshape(-1), m.inverse_body_inertia,
            [m.spring_stiffness, m.tyre_stiffness, m.inverse_unsprung_mass], m.static_load,
            model.damper.kernel_params]))
    coefficients = [etd_coefficients(model.decay_rate_per_s, step_s / substeps)
                    for model in models]
    return BatchArrays(np.ascontiguousarray(np.stack(columns, axis=-1)),
                       np.ascontiguousarray(np.stack(coefficients, axis=-1)))


class BatchWork:
    """The arrays a batch step writes, allocated once for ``n_runs`` runs."""

    def __init__(self, n_runs):
        shape = (N_STATES, n_runs)
        self.stages = np.zeros((7,) + shape)   # N(x), N(a), N(b), N(c), a, b, c
        self.roads = np.zeros((3, N_CORNERS, n_runs))   # at the start, middle, end of a substep


@njit(cache=True, error_model='numpy')
def _at_mount(p, g, values, first, r):
    """Body heave, pitch and roll values[first:first + 3, r] (positions, velocities or
    accelerations) at the corner whose geometry starts at row g of the parameters ``p``, summed
    in the order sus_plant.model sums them."""
    return (0.0 + p[g, r] * values[first, r] + p[g + 1, r] * values[first + 1, r]
            + p[g + 2, r] * values[first + 2, r])


@njit(cache=True, error_model='numpy')
def forcing_batch(x, road, current, arrays, out):
    """sus_plant.model.forcing of each run (a column of ``x``, ``road``, ``current``, ``out``),
    Bingham damper."""
    n_corners, n_runs = road.shape
    p = arrays.params
    body_acceleration = BODY_VELOCITY.start
    for j in range(N_BODY):
        for r in range(n_runs):
            out[BODY_POSITION.start + j, r] = x[BODY_VELOCITY.start + j, r]
            out[body_acceleration + j, r] = 0.0
    for c in range(n_corners):
        for r in range(n_runs):
            out[WHEEL_POSITION.start + c, r] = x[WHEEL_VELOCITY.start + c, r]
    with_yield = False
    for r in range(n_runs):
        with_yield |= p[DAMPER + YIELD_FORCE_MAX, r] != 0.0
    for c in range(n_corners):
        g = GEOMETRY + N_BODY * c
        # Plain arithmetic over the runs, so that it is vectorised; the yield force's tanh,
        # a call, comes in a loop of its own.
        for r in range(n_runs):
            position = _at_mount(p, g, x, BODY_POSITION.start, r)
            velocity = _at_mount(p, g, x, BODY_VELOCITY.start, r)
            deflection = position - x[WHEEL_POSITION.start + c, r]
            rate = velocity - x[WHEEL_VELOCITY.start + c, r]
            suspension = p[SPRING_STIFFNESS, r] * deflection + x[DAMPER_FORCE.start + c, r]
            tyre = p[TYRE_STIFFNESS, r] * (road[c, r] - x[WHEEL_POSITION.start + c, r])
            out[body_acceleration, r] -= p[g, r] * suspension
            out[body_acceleration + 1, r] -= p[g + 1, r] * suspension
            out[body_acceleration + 2, r] -= p[g + 2, r] * suspension
            out[WHEEL_VELOCITY.start + c, r] = (suspension + tyre) * p[INVERSE_UNSPRUNG_MASS, r]
            fraction = current[c, r] / p[DAMPER + CURRENT_MAX, r]
            damping = p[DAMPER + DAMPING_MIN, r] + (
                p[DAMPER + DAMPING_MAX, r] - p[DAMPER + DAMPING_MIN, r]) * fraction
            out[DAMPER_FORCE.start + c, r] = damping * rate
        if with_yield:
            for r in range(n_runs):
                yield_force = p[DAMPER + YIELD_FORCE_MAX, r] * (
                    current[c, r] / p[DAMPER + CURRENT_MAX, r])
                if yield_force != 0.0:
                    rate = (_at_mount(p, g, x, BODY_VELOCITY.start, r)
                            - x[WHEEL_VELOCITY.start + c, r])
                    out[DAMPER_FORCE.start + c, r] += yield_force * np.tanh(
                        rate / p[DAMPER + YIELD_VELOCITY, r])
        for r in range(n_runs):
            out[DAMPER_FORCE.start + c, r] *= 1.0 / p[DAMPER + TIME_CONSTANT, r]
    for j in range(N_BODY):
        for r in range(n_runs):
            out[body_acceleration + j, r] *= p[INVERSE_BODY_INERTIA + j, r]


@njit(cache=True, error_model='numpy')
def advance_batch(x, current, road_start, road_end, substeps, arrays, work_stages,
                  work_roads):
    """sus_plant.plant.advance of each run, in place on ``x`` (n_states, n_runs)."""
    n, n_runs = x.shape
    n_corners = road_start.shape[0]
    n_x, n_a, n_b, n_c = work_stages[0], work_stages[1], work_stages[2], work_stages[3]
    a, b, c = work_stages[4], work_stages[5], work_stages[6]
    road_0, road_half, road_1 = work_roads[0], work_roads[1], work_roads[2]
    coefficients = arrays.coefficients
    e, e_half, q = coefficients[E], coefficients[E_HALF], coefficients[Q]
    f1, f2, f3 = coefficients[F1], coefficients[F2], coefficients[F3]
    for s in range(substeps):
        start, middle, end = s / substeps, (s + 0.5) / substeps, (s + 1.0) / substeps
        for j in range(n_corners):
            for r in range(n_runs):
                rise = road_end[j, r] - road_start[j, r]
                road_0[j, r] = road_start[j, r] + rise * start
                road_half[j, r] = road_start[j, r] + rise * middle
                road_1[j, r] = road_start[j, r] + rise * end
        forcing_batch(x, road_0, current, arrays, n_x)
        for i in range(n):
            for r in range(n_runs):
                a[i, r] = e_half[i, r] * x[i, r] + q[i, r] * n_x[i, r]
        forcing_batch(a, road_half, current, arrays, n_a)
        for i in range(n):
            for r in range(n_runs):
                b[i, r] = e_half[i, r] * x[i, r] + q[i, r] * n_a[i, r]
        forcing_batch(b, road_half, current, arrays, n_b)
        for i in range(n):
            for r in range(n_runs):
                c[i, r] = e_half[i, r] * a[i, r] + q[i, r] * (2.0 * n_b[i, r] - n_x[i, r])
        forcing_batch(c, road_1, current, arrays, n_c)
        for i in range(n):
            for r in range(n_runs):
                x[i, r] = (e[i, r] * x[i, r] + f1[i, r] * n_x[i, r]
                           + 2.0 * f2[i, r] * (n_a[i, r] + n_b[i, r]) + f3[i, r] * n_c[i, r])


@njit(cache=True, error_model='numpy')
def outputs_batch(x, road, arrays, out):
    """sus_plant.model.outputs of each run: ``out`` (N_OUTPUTS, n_runs)."""
    n_corners, n_runs = road.shape
    p = arrays.params
    acceleration = OUT_BODY_ACCELERATION.start
    for j in range(N_BODY):
        for r in range(n_runs):
            out[OUT_BODY_POSITION.start + j, r] = x[BODY_POSITION.start + j, r]
            out[OUT_BODY_VELOCITY.start + j, r] = x[BODY_VELOCITY.start + j, r]
            out[acceleration + j, r] = 0.0
    # Three loops, each writing a few rows: past a handful, the compiler gives up
    # checking that the rows written do not overlap, and does not vectorise the loop.
    for c in range(n_corners):
        g = GEOMETRY + N_BODY * c
        for r in range(n_runs):
            position = _at_mount(p, g, x, BODY_POSITION.start, r)
            velocity = _at_mount(p, g, x, BODY_VELOCITY.start, r)
            out[OUT_CORNER_POSITION.start + c, r] = position
            out[OUT_CORNER_VELOCITY.start + c, r] = velocity
            out[OUT_DEFLECTION.start + c, r] = position - x[WHEEL_POSITION.start + c, r]
            out[OUT_DEFLECTION_RATE.start + c, r] = velocity - x[WHEEL_VELOCITY.start + c, r]
    for c in range(n_corners):
        for r in range(n_runs):
            out[OUT_WHEEL_POSITION.start + c, r] = x[WHEEL_POSITION.start + c, r]
            out[OUT_WHEEL_VELOCITY.start + c, r] = x[WHEEL_VELOCITY.start + c, r]
            out[OUT_DAMPER_FORCE.start + c, r] = x[DAMPER_FORCE.start + c, r]
    for c in range(n_corners):
        g = GEOMETRY + N_BODY * c
        for r in range(n_runs):
            suspension = (p[SPRING_STIFFNESS, r] * out[OUT_DEFLECTION.start + c, r]
                          + x[DAMPER_FORCE.start + c, r])
            tyre = p[TYRE_STIFFNESS, r] * (road[c, r] - x[WHEEL_POSITION.start + c, r])
            out[acceleration, r] -= p[g, r] * suspension
            out[acceleration + 1, r] -= p[g + 1, r] * suspension
            out[acceleration + 2, r] -= p[g + 2, r] * suspension
            out[OUT_WHEEL_ACCELERATION.start + c, r] = (
                (suspension + tyre) * p[INVERSE_UNSPRUNG_MASS, r])
            out[OUT_TYRE_FORCE.start + c, r] = tyre
            out[OUT_NORMALISED_TYRE_FORCE.start + c, r] = (
                (p[STATIC_LOAD + c, r] + tyre) / p[STATIC_LOAD + c, r])
    for j in range(N_BODY):
        for r in range(n_runs):
            out[acceleration + j, r] *= p[INVERSE_BODY_INERTIA + j, r]
    for c in range(n_corners):
        g = GEOMETRY + N_BODY * c
        for r in range(n_runs):
            out[OUT_CORNER_ACCELERATION.start + c, r] = _at_mount(p, g, out, acceleration, r)
