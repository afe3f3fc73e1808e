"""The plant: the model integrated at a fixed rate with held currents and a sampled road."""

from dataclasses import dataclass

import numpy as np
from numba import njit

from sus_plant.corners import N_CORNERS
from sus_plant.integrator import E_HALF, F1, F2, F3, E, Q, etd_coefficients
from sus_plant.model import forcing
from sus_plant.schema import parameter

# Rows of the plant's work array.
_N_X, _N_A, _N_B, _N_C, _A, _B, _C, _ROAD_START, _ROAD_MID, _ROAD_END = range(10)


@dataclass(frozen=True, kw_only=True)
class Stepping:
    """How the plant is stepped: the plant section of config/vehicle.yaml."""

    # The ride metrics' Wk weighting needs samples above 200 Hz.
    rate_hz: float = parameter('Hz', (250.0, 1e5), 'plant step rate; stamps are multiples of '
                               '1/rate')
    substeps: int = parameter('-', (1, 1000), 'integrator steps per plant step; bouc_wen '
                              'needs 8 (docs/model.md)')
    # Every node woken per tick costs some 0.1 ms of CPU: the road follows the ticks, not
    # the steps, and runs a tick ahead (docs/topics.md, "/clock").
    # Steps, not Hz: any of them suits any rate.
    clock_period_steps: int = parameter('steps', (1, 50), 'plant steps from one /clock tick '
                                        'of the plant node to the next')


def step_ns(rate_hz):
    """The plant step [ns] at ``rate_hz``; the nodes' stamps are whole multiples of it.
    ValueError for a rate whose step is not a whole number of nanoseconds."""
    step = round(1e9 / rate_hz)
    if abs(step * rate_hz - 1e9) > 1e-6 * 1e9:
        raise ValueError(f'rate_hz {rate_hz!r} does not give a whole number of nanoseconds')
    return step


class Plant:
    """The 11-DOF model stepped at a fixed rate, as the plant node runs it.

    Over each step the coil currents are held (zero-order hold, as a digital controller
    outputs them) and the road height under each wheel is interpolated linearly between the
    samples at the start and the end of the step.

    Parameters
    ----------
    model : VehicleModel
    road_start_m : (8,) array
        Road heights at t = 0 [m]; level if None.
    step_s : float
        Step [s]: 1 / Stepping.rate_hz.
    substeps : int
        ETDRK4 steps per plant step; 2 keeps the error in CG acceleration below
        1e-3 m/s^2 at 1 kHz with a margin of 7 with the Bingham damper, 8 with the stiffer
        Bouc-Wen one with a margin of 200 (docs/model.md).
    """

    def __init__(self, model, road_start_m, step_s, substeps):
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise ValueError(f'substeps must be an integer >= 1, got {substeps!r}')
        self.model = model
        self.step_s = float(step_s)
        self.substeps = substeps
        self.coefficients = etd_coefficients(model.decay_rate_per_s, self.step_s / substeps)
        # Everything the step needs is allocated here, once.
        self.work = np.zeros((10, model.n_states))
        self.state = np.empty(model.n_states)
        self.road_m = np.empty(N_CORNERS)
        self.reset(road_start_m)

    def reset(self, road_start_m=None):
        """Back to rest at t = 0 with the wheels on ``road_start_m`` [m]."""
        self.state[:] = self.model.initial_state()
        self.road_m[:] = 0.0 if road_start_m is None else _corner_vector(road_start_m,
                                                                           'road_start_m')
        self.steps = 0

    @property
    def time_s(self):
        return self.steps * self.step_s

    def step(self, current_A, road_end_m):
        """Advance one step with coil currents ``current_A`` and the road ``road_end_m`` at
        the end of the step. Returns the new state.

        Currents must already be valid (finite, within the damper's range): the plant
        node rejects bad commands before they get here.
        """
        road_end_m = _corner_vector(road_end_m, 'road_end_m')
        advance(self.state, _corner_vector(current_A, 'current_A'), self.road_m, road_end_m,
                self.substeps, self.coefficients, self.model.arrays,
                self.model.damper.kernel_params, self.work)
        self.road_m[:] = road_end_m
        self.steps += 1
        return self.state

    def outputs(self):
        """Measured quantities at the current step (see sus_plant.model.Outputs)."""
        return self.model.outputs(self.state, self.road_m)


@njit(cache=True, error_model='numpy')
def advance(x, current, road_start, road_end, substeps, coefficients, m, damper_params, work):
    """One plant step of ``substeps`` ETDRK4 steps, in place on ``x``.

    The road at the stages is the linear interpolation from ``road_start`` to ``road_end``.
    """
    n = x.shape[0]
    n_corners = road_start.shape[0]
    n_x, n_a, n_b, n_c = work[_N_X], work[_N_A], work[_N_B], work[_N_C]
    a, b, c = work[_A], work[_B], work[_C]
    road_0 = work[_ROAD_START, :n_corners]
    road_half = work[_ROAD_MID, :n_corners]
    road_1 = work[_ROAD_END, :n_corners]
    e, e_half, q = coefficients[E], coefficients[E_HALF], coefficients[Q]
    f1, f2, f3 = coefficients[F1], coefficients[F2], coefficients[F3]
    for s in range(substeps):
        start, middle, end = s / substeps, (s + 0.5) / substeps, (s + 1.0) / substeps
        for j in range(n_corners):
            rise = road_end[j] - road_start[j]
            road_0[j] = road_start[j] + rise * start
            road_half[j] = road_start[j] + rise * middle
            road_1[j] = road_start[j] + rise * end
        forcing(x, road_0, current, m, damper_params, n_x)
        for i in range(n):
            a[i] = e_half[i] * x[i] + q[i] * n_x[i]
        forcing(a, road_half, current, m, damper_params, n_a)
        for i in range(n):
            b[i] = e_half[i] * x[i] + q[i] * n_a[i]
        forcing(b, road_half, current, m, damper_params, n_b)
        for i in range(n):
            c[i] = e_half[i] * a[i] + q[i] * (2.0 * n_b[i] - n_x[i])
        forcing(c, road_1, current, m, damper_params, n_c)
        for i in range(n):
            x[i] = (e[i] * x[i] + f1[i] * n_x[i] + 2.0 * f2[i] * (n_a[i] + n_b[i])
                    + f3[i] * n_c[i])


def _corner_vector(values, name):
    array = np.asarray(values, dtype=float).reshape(-1)
    if array.shape != (N_CORNERS,):
        raise ValueError(f'{name} must have {N_CORNERS} values, got {array.size}')
    return array
