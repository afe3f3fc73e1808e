"""Vehicle parameters of the 11-DOF model, validated, in SI units."""

from dataclasses import dataclass, fields
from math import inf

import numpy as np

from sus_plant.corners import N_CORNERS
from sus_plant.schema import parameter

STANDARD_GRAVITY_M_PER_S2 = 9.80665


class ParameterError(ValueError):
    """A parameter is missing, of the wrong type or out of range; the message names it."""


@dataclass(frozen=True)
class VehicleParams:
    """Parameters of the 8x8 vehicle (Table I of the paper, plus the tyre), SI units.

    Each field's unit, range and meaning are in its schema entry (sus_plant.schema); the
    values in config/vehicle.yaml, with their sources in docs/model.md.
    """

    sprung_mass_kg: float = parameter(
        'kg', (0.0, inf), 'mass of the rigid body carried by the eight suspensions')
    pitch_inertia_kg_m2: float = parameter(
        'kg m^2', (0.0, inf), 'moment of inertia of the sprung mass about its lateral axis '
        'through the CG')
    roll_inertia_kg_m2: float = parameter(
        'kg m^2', (0.0, inf), 'moment of inertia of the sprung mass about its longitudinal '
        'axis through the CG')
    unsprung_mass_kg: float = parameter('kg', (0.0, inf), 'mass of one wheel station')
    spring_stiffness_N_per_m: float = parameter(
        'N/m', (0.0, inf), 'suspension spring rate at the wheel, per corner')
    tyre_stiffness_N_per_m: float = parameter(
        'N/m', (0.0, inf), 'vertical tyre rate, per wheel; the tyre has no damping')
    # A land vehicle's axles are within 10 m of its CG.
    axle_positions_m: tuple = parameter(
        'm', (-10.0, 10.0), 'longitudinal position of axles 1..4 from the CG, positive '
        'forward, front first')
    track_width_m: float = parameter(
        'm', (0.0, inf), 'lateral distance between left and right wheel centres')
    suspension_travel_limit_m: float = parameter(
        'm', (0.0, inf), 'wheel travel from static equilibrium to the stops, the same in '
        'jounce and rebound; not in the paper (no stops): it only scales the travel metric')

    def __post_init__(self):
        for field in fields(self):
            if field.name == 'axle_positions_m':
                continue
            value = getattr(self, field.name)
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise ParameterError(f'{field.name} must be a number, got {value!r}')
            if not np.isfinite(value) or value <= 0.0:
                raise ParameterError(f'{field.name} must be finite and > 0, got {value!r}')
        axles = self.axle_positions_m
        if (not isinstance(axles, (list, tuple)) or len(axles) != 4
                or not all(isinstance(x, (int, float)) and np.isfinite(x) for x in axles)):
            raise ParameterError(f'axle_positions_m must be 4 finite numbers, got {axles!r}')
        if not all(np.diff(axles) < 0.0):
            # Two axles in one place would be two wheels on one spot of the road.
            raise ParameterError(f'axle_positions_m must run from front (largest) to rear, '
                                 f'each behind the one before, got {list(axles)!r}')
        object.__setattr__(self, 'axle_positions_m', tuple(float(x) for x in axles))
        with np.errstate(all='ignore'):
            loads = self.static_corner_loads_N()
        if not np.all(np.isfinite(loads)):
            raise ParameterError(f'the static corner loads are not finite numbers '
                                 f'({loads.tolist()} N): a mass or a length too large')
        if not np.all(loads > 0.0):
            # The loads divide the tyre forces (normalised tyre force): each must be > 0.
            raise ParameterError(
                f'axle_positions_m {list(axles)!r} leave a wheel without load at rest (lowest '
                f'static corner load {loads.min():.4g} N): the axles must lie on both sides of '
                f'the CG')

    @classmethod
    def from_params(cls, **params):
        """Build from keyword parameters, naming any missing or unknown key."""
        names = {field.name for field in fields(cls)}
        missing = sorted(names - set(params))
        if missing:
            raise ParameterError(f'missing parameter(s): {", ".join(missing)}')
        unknown = sorted(set(params) - names)
        if unknown:
            raise ParameterError(f'unknown parameter(s): {", ".join(unknown)}')
        return cls(**params)

    @property
    def corner_x_m(self):
        """Longitudinal position of each corner from the CG, positive forward [m], shape (8,)."""
        return np.repeat(self.axle_positions_m, 2)

    @property
    def corner_y_m(self):
        """Lateral position of each corner from the CG, positive left [m], shape (8,)."""
        return np.tile([self.track_width_m / 2.0, -self.track_width_m / 2.0], 4)

    @property
    def corner_geometry(self):
        """Matrix G (8, 3) with z_corner = G @ [z, theta, phi]: rows [1, x_i, y_i]."""
        return np.column_stack([np.ones(N_CORNERS), self.corner_x_m, self.corner_y_m])

    def static_corner_loads_N(self, g=STANDARD_GRAVITY_M_PER_S2):
        """Static vertical tyre load of each wheel at rest on level ground [N], shape (8,).

        Eight equal springs under a rigid body make the load split statically indeterminate;
        it follows from the equilibrium of the sprung mass on the series spring/tyre rates.
        With corner load F_i = k_e (d + x_i theta0), force and pitch-moment balance give
        theta0 = -d sum(x) / sum(x^2) and d from sum(F_i) = m_s g.
        """
        x = self.corner_x_m
        # F_i proportional to 1 + a x_i with a = -sum(x)/sum(x^2) (no pitch moment).
        shape = 1.0 - x * x.sum() / (x * x).sum()
        sprung_share = self.sprung_mass_kg * g * shape / shape.sum()
        return sprung_share + self.unsprung_mass_kg * g
