"""The 11-DOF vehicle model: state layout, right-hand side and per-step outputs.

State vector x (docs/model.md gives the equations)::

    x[0:3]    z [m], theta [rad], phi [rad]          heave (up), pitch (nose up), roll (left up)
    x[3:11]   z_u1..z_u8 [m]                         wheel displacements, corner order CORNERS
    x[11:14]  dz, dtheta, dphi [m/s, rad/s]
    x[14:22]  dz_u1..dz_u8 [m/s]
    x[22:30]  f_1..f_8 [N]                           MR damper forces (lagged)

and, with the ``bouc_wen`` damper (sus_plant.damper.BoucWenDamper), its states per corner::

    x[30:38]  u_1..u_8 [A]                           coil currents (lagged)
    x[38:46]  z_1..z_8 [m]                           hysteretic deformations

All displacements are from static equilibrium, so gravity does not appear.
"""

from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numba import njit

from sus_plant.corners import N_CORNERS
from sus_plant.damper import (
    BOUC_WEN,
    COIL_TIME_CONSTANT,
    MODEL,
    TIME_CONSTANT,
    YIELD_VELOCITY,
    bingham_coefficient,
    bouc_wen_force,
    hysteresis_rate,
    steady_force,
)

#: The body's degrees of freedom, in their order wherever the body has three entries (the
#: state, the outputs, the columns of the corner geometry G).
N_BODY = 3
HEAVE, PITCH, ROLL = range(N_BODY)


def _layout(fields):
    """{name: slice} of quantities (name, size) stored one after the other."""
    slices = {}
    start = 0
    for name, size in fields:
        slices[name] = slice(start, start + size)
        start += size
    return slices


#: State quantities and their sizes, in the order of the state vector (module docstring).
#: The last two are the Bouc-Wen damper's, in the order of its internal_decay_rates_per_s;
#: the other models' states end before them, at N_STATES.
STATE_FIELDS = (
    ('body_position', N_BODY), ('wheel_position', N_CORNERS), ('body_velocity', N_BODY),
    ('wheel_velocity', N_CORNERS), ('damper_force', N_CORNERS),
    ('coil_current', N_CORNERS), ('hysteresis', N_CORNERS),
)
STATE_SLICES = _layout(STATE_FIELDS)
# Module-level slices are compile-time constants in the kernels, ``.start`` included.
BODY_POSITION = STATE_SLICES['body_position']
WHEEL_POSITION = STATE_SLICES['wheel_position']
BODY_VELOCITY = STATE_SLICES['body_velocity']
WHEEL_VELOCITY = STATE_SLICES['wheel_velocity']
DAMPER_FORCE = STATE_SLICES['damper_force']
COIL_CURRENT = STATE_SLICES['coil_current']
HYSTERESIS = STATE_SLICES['hysteresis']
N_STATES = DAMPER_FORCE.stop

#: Output quantities and their sizes, in the order of the flat output vector.
OUTPUT_FIELDS = (
    ('body_position', N_BODY), ('body_velocity', N_BODY), ('body_acceleration', N_BODY),
    ('corner_position', N_CORNERS), ('corner_velocity', N_CORNERS),
    ('corner_acceleration', N_CORNERS), ('wheel_position', N_CORNERS),
    ('wheel_velocity', N_CORNERS), ('wheel_acceleration', N_CORNERS),
    ('deflection', N_CORNERS), ('deflection_rate', N_CORNERS), ('damper_force', N_CORNERS),
    ('tyre_force', N_CORNERS), ('normalised_tyre_force', N_CORNERS),
)
OUTPUT_SLICES = _layout(OUTPUT_FIELDS)
N_OUTPUTS = sum(size for _, size in OUTPUT_FIELDS)
# The output kernel's view of OUTPUT_SLICES (it cannot read a dict).
OUT_BODY_POSITION = OUTPUT_SLICES['body_position']
OUT_BODY_VELOCITY = OUTPUT_SLICES['body_velocity']
OUT_BODY_ACCELERATION = OUTPUT_SLICES['body_acceleration']
OUT_CORNER_POSITION = OUTPUT_SLICES['corner_position']
OUT_CORNER_VELOCITY = OUTPUT_SLICES['corner_velocity']
OUT_CORNER_ACCELERATION = OUTPUT_SLICES['corner_acceleration']
OUT_WHEEL_POSITION = OUTPUT_SLICES['wheel_position']
OUT_WHEEL_VELOCITY = OUTPUT_SLICES['wheel_velocity']
OUT_WHEEL_ACCELERATION = OUTPUT_SLICES['wheel_acceleration']
OUT_DEFLECTION = OUTPUT_SLICES['deflection']
OUT_DEFLECTION_RATE = OUTPUT_SLICES['deflection_rate']
OUT_DAMPER_FORCE = OUTPUT_SLICES['damper_force']
OUT_TYRE_FORCE = OUTPUT_SLICES['tyre_force']
OUT_NORMALISED_TYRE_FORCE = OUTPUT_SLICES['normalised_tyre_force']

#: Constant arrays of the right-hand side, as the compiled kernels take them.
#: Reciprocals stand in for divisions in the kernels' inner loops.
ModelArrays = namedtuple('ModelArrays', [
    'geometry', 'inverse_body_inertia', 'spring_stiffness', 'tyre_stiffness',
    'inverse_unsprung_mass', 'static_load'])


@dataclass
class Outputs:
    """What the plant measures at one instant; arrays of 8 are per corner [SI units]."""

    body_position: np.ndarray           # z [m], theta [rad], phi [rad]
    body_velocity: np.ndarray           # [m/s, rad/s, rad/s]
    body_acceleration: np.ndarray       # at the CG [m/s^2, rad/s^2, rad/s^2]
    corner_position: np.ndarray         # body at the suspension mount [m]
    corner_velocity: np.ndarray         # its absolute vertical velocity [m/s]
    corner_acceleration: np.ndarray     # its absolute vertical acceleration [m/s^2]
    wheel_position: np.ndarray          # [m]
    wheel_velocity: np.ndarray          # [m/s]
    wheel_acceleration: np.ndarray      # [m/s^2]
    deflection: np.ndarray              # corner - wheel, positive in extension [m]
    deflection_rate: np.ndarray         # [m/s]
    damper_force: np.ndarray            # resisting extension [N]
    tyre_force: np.ndarray              # dynamic part, positive in compression [N]
    normalised_tyre_force: np.ndarray   # total tyre load / static load [-]

    @classmethod
    def from_vector(cls, vector):
        """Views into a flat output vector (layout OUTPUT_FIELDS)."""
        return cls(**{name: vector[OUTPUT_SLICES[name]] for name, _ in OUTPUT_FIELDS})


class VehicleModel:
    """Right-hand side of the 11-DOF model with an MR damper at each corner.

    Parameters
    ----------
    vehicle : VehicleParams
    damper : BinghamDamper or BoucWenDamper
        Its states, if any, follow the N_STATES of the others (``n_states`` in all).
    """

    def __init__(self, vehicle, damper):
        self.vehicle = vehicle
        self.damper = damper
        self.geometry = vehicle.corner_geometry
        self.body_inertia = np.array([vehicle.sprung_mass_kg, vehicle.pitch_inertia_kg_m2,
                                      vehicle.roll_inertia_kg_m2])
        self.static_load_N = vehicle.static_corner_loads_N()
        # The damper forces, and the damper's states that have one, have a linear stiff
        # part; see sus_plant.integrator.
        internal_rates = np.repeat(damper.internal_decay_rates_per_s, N_CORNERS)
        self.n_states = N_STATES + internal_rates.size
        self.decay_rate_per_s = np.zeros(self.n_states)
        self.decay_rate_per_s[DAMPER_FORCE] = damper.decay_rate_per_s
        self.decay_rate_per_s[N_STATES:] = internal_rates
        self.arrays = self._build_arrays()

    def _build_arrays(self):
        vehicle = self.vehicle
        return ModelArrays(self.geometry.copy(), 1.0 / self.body_inertia,
                           float(vehicle.spring_stiffness_N_per_m),
                           float(vehicle.tyre_stiffness_N_per_m),
                           1.0 / vehicle.unsprung_mass_kg, self.static_load_N.copy())

    def initial_state(self):
        """State at rest in static equilibrium (and coils without current)."""
        return np.zeros(self.n_states)

    def derivative(self, x, current, road):
        """dx/dt for coil currents ``current`` [A] and road heights ``road`` [m], (8,) each."""
        result = np.empty(self.n_states)
        forcing(np.asarray(x, float), np.asarray(road, float), np.asarray(current, float),
                self.arrays, self.damper.kernel_params, result)
        return result - self.decay_rate_per_s * x

    def states_from_corners(self, corner_position, corner_velocity, wheel_position,
                            wheel_velocity, damper_force):
        """States (n, N_STATES) from n samples of the per-corner quantities, (n, 8) each.

        The body's heave, pitch and roll follow from its eight corners (z_s = G q, solved
        by least squares: exact for a rigid body), so the per-corner topics of the plant
        hold its whole state, except the damper's own states (coil current, hysteresis),
        which they do not carry: those are NaN.
        """
        states = np.full((len(corner_position), self.n_states), np.nan)
        states[:, BODY_POSITION] = np.linalg.lstsq(self.geometry, np.asarray(corner_position).T,
                                                   rcond=None)[0].T
        states[:, BODY_VELOCITY] = np.linalg.lstsq(self.geometry, np.asarray(corner_velocity).T,
                                                   rcond=None)[0].T
        states[:, WHEEL_POSITION] = wheel_position
        states[:, WHEEL_VELOCITY] = wheel_velocity
        states[:, DAMPER_FORCE] = damper_force
        return states

    def outputs(self, x, road):
        """The measured quantities at state ``x`` with the wheels on ``road`` [m]."""
        vector = np.empty(N_OUTPUTS)
        outputs(np.asarray(x, float), np.asarray(road, float), self.arrays, vector)
        return Outputs.from_vector(vector)


@njit(cache=True, error_model='numpy')
def _corner(x, road, m, c):
    """Corner c at state x: body position and velocity at the mount, deflection, its rate,
    suspension force (spring + damper, pulling body and wheel together) and tyre force."""
    position = 0.0
    velocity = 0.0
    for j in range(N_BODY):
        position += m.geometry[c, j] * x[BODY_POSITION.start + j]
        velocity += m.geometry[c, j] * x[BODY_VELOCITY.start + j]
    deflection = position - x[WHEEL_POSITION.start + c]
    rate = velocity - x[WHEEL_VELOCITY.start + c]
    suspension = m.spring_stiffness * deflection + x[DAMPER_FORCE.start + c]
    tyre = m.tyre_stiffness * (road[c] - x[WHEEL_POSITION.start + c])
    return position, velocity, deflection, rate, suspension, tyre


# Inlined into its callers: a call passes its eight arrays field by field, which cost the
# plant step as much again as the forcing itself.
@njit(cache=True, error_model='numpy', inline='always')
def forcing(x, road, current, m, damper_params, out):
    """dx/dt + decay_rate * x into ``out``, with coil currents ``current`` [A] commanded.

    The linear decays -f / tau of the damper forces (and -u / tau_coil of the Bouc-Wen
    damper's coil currents) are left to the integrator; their forcing here is F / tau
    (and I / tau_coil).
    """
    # A loop bound known at compile time (N_CORNERS) makes numba unroll the corner loops,
    # which slows the plant step by a tenth.
    n_corners = road.shape[0]
    # The rates of the velocities are the accelerations.
    body_acceleration = BODY_VELOCITY.start
    wheel_acceleration = WHEEL_VELOCITY.start
    damper_force = DAMPER_FORCE.start
    coil_current = COIL_CURRENT.start
    hysteresis = HYSTERESIS.start
    # d(position)/dt = velocity. Element loops: numba's slice copies cost a tenth of the call.
    for j in range(N_BODY):
        out[BODY_POSITION.start + j] = x[BODY_VELOCITY.start + j]
        out[body_acceleration + j] = 0.0
    for c in range(n_corners):
        out[WHEEL_POSITION.start + c] = x[WHEEL_VELOCITY.start + c]
    inverse_tau = 1.0 / damper_params[TIME_CONSTANT]
    bouc_wen = damper_params[MODEL] == BOUC_WEN
    for c in range(n_corners):
        _, _, _, rate, suspension, tyre = _corner(x, road, m, c)
        for j in range(N_BODY):
            out[body_acceleration + j] -= m.geometry[c, j] * suspension
        out[wheel_acceleration + c] = (suspension + tyre) * m.inverse_unsprung_mass
        if bouc_wen:
            z = x[hysteresis + c]
            out[damper_force + c] = bouc_wen_force(x[coil_current + c], z, rate,
                                                   damper_params) * inverse_tau
            out[coil_current + c] = current[c] / damper_params[COIL_TIME_CONSTANT]
            out[hysteresis + c] = hysteresis_rate(z, rate, damper_params)
        else:
            damping, yield_force = bingham_coefficient(current[c], damper_params)
            out[damper_force + c] = steady_force(
                damping, yield_force, rate, damper_params[YIELD_VELOCITY]) * inverse_tau
    for j in range(N_BODY):
        out[body_acceleration + j] *= m.inverse_body_inertia[j]


@njit(cache=True, error_model='numpy')
def outputs(x, road, m, out):
    """Fill the flat output vector ``out`` (layout OUTPUT_FIELDS) at state ``x``."""
    n_corners = road.shape[0]  # not N_CORNERS: see forcing
    body_acceleration = OUT_BODY_ACCELERATION.start
    for j in range(N_BODY):   # element loops: see forcing
        out[OUT_BODY_POSITION.start + j] = x[BODY_POSITION.start + j]
        out[OUT_BODY_VELOCITY.start + j] = x[BODY_VELOCITY.start + j]
        out[body_acceleration + j] = 0.0  # generalised forces, summed below, then / inertias
    for c in range(n_corners):
        position, velocity, deflection, rate, suspension, tyre = _corner(x, road, m, c)
        for j in range(N_BODY):
            out[body_acceleration + j] -= m.geometry[c, j] * suspension
        out[OUT_CORNER_POSITION.start + c] = position
        out[OUT_CORNER_VELOCITY.start + c] = velocity
        out[OUT_WHEEL_POSITION.start + c] = x[WHEEL_POSITION.start + c]
        out[OUT_WHEEL_VELOCITY.start + c] = x[WHEEL_VELOCITY.start + c]
        out[OUT_WHEEL_ACCELERATION.start + c] = (suspension + tyre) * m.inverse_unsprung_mass
        out[OUT_DEFLECTION.start + c] = deflection
        out[OUT_DEFLECTION_RATE.start + c] = rate
        out[OUT_DAMPER_FORCE.start + c] = x[DAMPER_FORCE.start + c]
        out[OUT_TYRE_FORCE.start + c] = tyre
        out[OUT_NORMALISED_TYRE_FORCE.start + c] = (m.static_load[c] + tyre) / m.static_load[c]
    for j in range(N_BODY):
        out[body_acceleration + j] *= m.inverse_body_inertia[j]
    for c in range(n_corners):
        acceleration = 0.0
        for j in range(N_BODY):
            acceleration += m.geometry[c, j] * out[body_acceleration + j]
        out[OUT_CORNER_ACCELERATION.start + c] = acceleration
