"""Clipped-optimal control: an LQR force law on the linear 11-DOF model, made semi-active.

The design model is sus_plant.model's without damping, the road flat and the eight damper
forces u as inputs (u_i > 0 resisting extension)::

    M q'' = -K q + B_u u,    q = (z, theta, phi, z_u1..z_u8)

with the corner geometry G (z_corner = G (z, theta, phi)): body rows of K = k_s [G^T G,
-G^T], wheel rows k_s [-G, I] + k_t [0, I], B_u = [-G^T; I]. The LQR minimises

    J = integral of  sum_j (y_j / y_j,scale)^2 + sum_i (u_i / force_scale)^2  dt

over the body's heave, pitch and roll accelerations, the eight deflections and the eight
wheel displacements (the tyre deflections on a flat road): each scale [SI] is the size of
that quantity that costs as much as ``force_scale_N`` of one damper's force (Bryson's
rule). The accelerations depend on u, so J has a cross term; scipy's continuous algebraic
Riccati solver takes it. The optimal force u = -K_x x is applied where the damper can:
c = clip(u / v_r, c_min, c_max) where u v_r > 0, else c_min (clipped-optimal, Dyke et al.).
"""

from dataclasses import dataclass

import numpy as np
from numba import njit

from sus_controller.law import (
    CORNER_DISPLACEMENT,
    CORNER_VELOCITY,
    DEFLECTION_RATE,
    WHEEL_DISPLACEMENT,
    WHEEL_VELOCITY,
    DampingLaw,
    DampingRange,
    ratio_damping,
)
from sus_plant.corners import N_CORNERS
from sus_plant.schema import parameter

#: The measurement rows the gain acts on, in the order of its middle axis.
STATE_ROWS = (CORNER_DISPLACEMENT, WHEEL_DISPLACEMENT, CORNER_VELOCITY, WHEEL_VELOCITY)
_N_DOF = 3 + N_CORNERS


def _scale(unit, range, what):
    return parameter(unit, range, f'lqr: {what} costing as much as force_scale_N',
                     changeable=True)


# The cost scales (Bryson's rule): a few decades either side of the sizes that matter on a
# vehicle (1 m/s^2, 0.1 m travel, 10 kN), beyond which the Riccati equation is ill-conditioned.
@dataclass(frozen=True, kw_only=True)
class ClippedLqrParameters(DampingRange):
    heave_acceleration_scale_m_per_s2: float = _scale('m/s^2', (1e-3, 1e3),
                                                      'heave acceleration')
    pitch_acceleration_scale_rad_per_s2: float = _scale('rad/s^2', (1e-3, 1e3),
                                                        'pitch acceleration')
    roll_acceleration_scale_rad_per_s2: float = _scale('rad/s^2', (1e-3, 1e3),
                                                       'roll acceleration')
    deflection_scale_m: float = _scale('m', (1e-4, 10.0), 'suspension deflection')
    wheel_displacement_scale_m: float = _scale('m', (1e-4, 10.0), 'wheel displacement')
    force_scale_N: float = parameter('N', (1.0, 1e7), "lqr: damper force of unit cost "
                                     "(Bryson's rule)", changeable=True)


#: The cost scales, in the order lqr_gain takes them.
SCALES = ('heave_acceleration_scale_m_per_s2', 'pitch_acceleration_scale_rad_per_s2',
          'roll_acceleration_scale_rad_per_s2', 'deflection_scale_m',
          'wheel_displacement_scale_m')
# Layout of the kernel's params, its own rather than the parameters' order: the damping
# bounds, then the gain (8, 4, 8) flattened.
LOW, HIGH, GAIN_START = range(3)


def linear_model(vehicle):
    """(A, B) of the undamped linear 11-DOF model, x = (q, q'), u = damper forces [N].

    A is (22, 22), B (22, 8); q = (z [m], theta [rad], phi [rad], z_u1..z_u8 [m]).
    """
    geometry = vehicle.corner_geometry
    k_s, k_t = vehicle.spring_stiffness_N_per_m, vehicle.tyre_stiffness_N_per_m
    identity = np.eye(N_CORNERS)
    stiffness = np.block([[k_s * geometry.T @ geometry, -k_s * geometry.T],
                          [-k_s * geometry, (k_s + k_t) * identity]])
    force_input = np.vstack([-geometry.T, identity])
    inverse_mass = 1.0 / np.concatenate([
        [vehicle.sprung_mass_kg, vehicle.pitch_inertia_kg_m2, vehicle.roll_inertia_kg_m2],
        np.full(N_CORNERS, vehicle.unsprung_mass_kg)])
    a = np.block([[np.zeros((_N_DOF, _N_DOF)), np.eye(_N_DOF)],
                  [-inverse_mass[:, None] * stiffness, np.zeros((_N_DOF, _N_DOF))]])
    b = np.vstack([np.zeros((_N_DOF, N_CORNERS)), inverse_mass[:, None] * force_input])
    return a, b


def lqr_gain(vehicle, scales, force_scale_N):
    """State-feedback gain K_x (8, 22) of the LQR: u = -K_x x minimises J (module doc).

    ``scales``: (heave acceleration [m/s^2], pitch and roll accelerations [rad/s^2],
    deflection [m], wheel displacement [m]).
    """
    # Imported here: scipy.linalg takes a second or more to load, and every node imports the
    # law registry while only an lqr controller needs it.
    from scipy.linalg import solve_continuous_are

    a, b = linear_model(vehicle)
    heave, pitch, roll, deflection, wheel = scales
    geometry = vehicle.corner_geometry
    body_acceleration = slice(_N_DOF, _N_DOF + 3)
    # Performance outputs y = C x + D u.
    c = np.vstack([a[body_acceleration],
                   np.hstack([geometry, -np.eye(N_CORNERS), np.zeros((N_CORNERS, _N_DOF))]),
                   np.hstack([np.zeros((N_CORNERS, 3)), np.eye(N_CORNERS),
                              np.zeros((N_CORNERS, _N_DOF))])])
    d = np.vstack([b[body_acceleration], np.zeros((2 * N_CORNERS, N_CORNERS))])
    weight = np.diag(1.0 / np.concatenate([[heave, pitch, roll], np.full(N_CORNERS, deflection),
                                           np.full(N_CORNERS, wheel)]) ** 2)
    q = c.T @ weight @ c
    r = d.T @ weight @ d + np.eye(N_CORNERS) / force_scale_N ** 2
    s = c.T @ weight @ d
    p = solve_continuous_are(a, b, q, r, s=s)
    return np.linalg.solve(r, b.T @ p + s.T)


def corner_gain(vehicle, state_gain):
    """The gain (8, 4, 8) on the per-corner measurement rows STATE_ROWS.

    The body's (z, theta, phi) and rates follow from its corners by least squares (exact
    for a rigid body): q_body = G^+ z_corner.
    """
    to_body = np.linalg.pinv(vehicle.corner_geometry)
    body, wheel = slice(0, 3), slice(3, _N_DOF)
    body_rate, wheel_rate = slice(_N_DOF, _N_DOF + 3), slice(_N_DOF + 3, 2 * _N_DOF)
    return np.stack([state_gain[:, body] @ to_body, state_gain[:, wheel],
                     state_gain[:, body_rate] @ to_body, state_gain[:, wheel_rate]], axis=1)


@njit(cache=True, error_model='numpy')
def clipped_lqr(measured, params, damping):
    low, high = params[LOW], params[HIGH]
    n_corners = damping.shape[0]
    n_rows = 4
    rows = (CORNER_DISPLACEMENT, WHEEL_DISPLACEMENT, CORNER_VELOCITY, WHEEL_VELOCITY)
    for i in range(n_corners):
        demand = 0.0
        for r in range(n_rows):
            start = GAIN_START + (i * n_rows + r) * n_corners
            row = rows[r]
            for j in range(n_corners):
                demand -= params[start + j] * measured[row, j]
        damping[i] = ratio_damping(demand, measured[DEFLECTION_RATE, i], low, high)


class ClippedLqr(DampingLaw):
    """Clipped-optimal LQR: c = clip(u / v_r, c_min, c_max) where u v_r > 0, else c_min.

    u = -K (z_corner, z_u, v_corner, v_u) [N] is the LQR force of the module doc, K
    computed from the vehicle at construction; v_r the extension rate [m/s]. Scales [SI]
    weight the cost (Bryson's rule), damping in N s/m.

    Parameters
    ----------
    damper : damper model (sus_plant.damper)
    vehicle : sus_plant.VehicleParams the gain is designed on
    """

    name = 'lqr'
    reads = ('corner_displacement', 'corner_velocity', 'wheel_displacement', 'wheel_velocity',
             'deflection_rate')
    Parameters = ClippedLqrParameters
    ordered = (('damping_min_N_s_per_m', 'damping_max_N_s_per_m'),)
    needs_vehicle = True
    kernel = staticmethod(clipped_lqr)

    def __init__(self, damper, vehicle, **values):
        super().__init__(damper, **values)
        self.vehicle = vehicle
        self.state_gain = lqr_gain(vehicle, [getattr(self, key) for key in SCALES],
                                   self.force_scale_N)
        self.gain = corner_gain(vehicle, self.state_gain)
        self.params = np.concatenate([[self.damping_min_N_s_per_m, self.damping_max_N_s_per_m],
                                      self.gain.ravel()])
