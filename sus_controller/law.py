"""What every control law shares: its measurement, its command and its interface."""

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from sus_plant.corners import N_CORNERS
from sus_plant.params import ParameterError
from sus_plant.schema import parameter, schema

#: The quantities a law can read, in the row order of the measurement array its kernel takes.
FIELDS = ('corner_displacement', 'corner_velocity', 'corner_acceleration',
          'wheel_displacement', 'wheel_velocity', 'deflection', 'deflection_rate')
N_FIELDS = len(FIELDS)
# Rows of the measurement array, for the kernels.
CORNER_DISPLACEMENT, CORNER_VELOCITY, CORNER_ACCELERATION, WHEEL_DISPLACEMENT, \
    WHEEL_VELOCITY, DEFLECTION, DEFLECTION_RATE = range(N_FIELDS)
#: The plant output (sus_plant.model.OUTPUT_FIELDS) that holds each field.
OUTPUT_OF_FIELD = {**{name: name for name in FIELDS},
                   'corner_displacement': 'corner_position',
                   'wheel_displacement': 'wheel_position'}


def _unmeasured():
    return np.full(N_CORNERS, np.nan)


@dataclass(kw_only=True)
class Measurement:
    """What a corner-level law reads, arrays of 8 in corner order [SI units].

    A field not given is NaN: a law that reads it commands NaN, which the plant rejects,
    rather than quietly use zeros.

    corner_displacement : body displacement at each suspension mount, from static
        equilibrium, positive up [m]
    corner_velocity : its absolute vertical velocity [m/s]
    corner_acceleration : its absolute vertical acceleration [m/s^2]
    wheel_displacement : wheel displacement from static equilibrium, positive up [m]
    wheel_velocity : absolute vertical velocity of each wheel [m/s]
    deflection : corner_displacement - wheel_displacement, positive in extension [m]
    deflection_rate : corner_velocity - wheel_velocity, positive in extension [m/s]
    """

    corner_displacement: np.ndarray = field(default_factory=_unmeasured)
    corner_velocity: np.ndarray = field(default_factory=_unmeasured)
    corner_acceleration: np.ndarray = field(default_factory=_unmeasured)
    wheel_displacement: np.ndarray = field(default_factory=_unmeasured)
    wheel_velocity: np.ndarray = field(default_factory=_unmeasured)
    deflection: np.ndarray = field(default_factory=_unmeasured)
    deflection_rate: np.ndarray = field(default_factory=_unmeasured)

    @classmethod
    def from_outputs(cls, outputs):
        """The measurement a law gets from the plant's outputs (sus_plant.model.Outputs)."""
        return cls(**{name: getattr(outputs, OUTPUT_OF_FIELD[name]) for name in FIELDS})

    def as_array(self, out=None):
        """The fields as rows of an array (N_FIELDS, 8), in the order of FIELDS."""
        if out is None:
            out = np.empty((N_FIELDS, N_CORNERS))
        for row, name in enumerate(FIELDS):
            out[row] = getattr(self, name)
        return out


@dataclass
class Command:
    """Per-corner damper command: coil current [A] and the force it is meant to make [N]."""

    current_A: np.ndarray
    force_N: np.ndarray


#: Range of the damping coefficients and gains of the laws [N s/m]: 1e6 is over 20 times
#: the paper's largest (44 kN s/m), more than the damper of any road vehicle gives.
DAMPING_RANGE = (0.0, 1e6)


@dataclass(frozen=True, kw_only=True)
class DampingRange:
    """The parameters of a law that clips its damping to a range."""

    damping_min_N_s_per_m: float = parameter('N s/m', DAMPING_RANGE, 'least damping the law '
                                             'asks for', changeable=True)
    damping_max_N_s_per_m: float = parameter('N s/m', DAMPING_RANGE, 'most damping the law '
                                             'asks for', changeable=True)


def kernel_indices(parameters, *names):
    """Positions of ``names`` in the kernel's ``params``: the field order of ``parameters``.

    A law's module keeps them as module-level ints, which its compiled kernel reads as
    constants.
    """
    order = list(schema(parameters))
    return tuple(order.index(name) for name in names)


class DampingLaw:
    """A semi-active law that decides a damping coefficient per corner.

    A law is a compiled kernel ``kernel(measured, params, damping_out)``: ``measured`` is
    the measurement as an array (N_FIELDS, 8) (rows in the order of FIELDS), ``params`` its
    parameters as a float array in the field order of ``Parameters`` (positions from
    ``kernel_indices``), ``damping_out`` the damping per corner [N s/m] it fills.
    A kernel reads only the rows its law lists in ``reads``. ``update`` turns the damping
    into the force demand c * v and the coil current the damper needs. The offline loop
    (sus.simulation) calls the same kernel, so a law computes the same numbers offline and
    in a node.

    Parameters
    ----------
    damper : damper model (sus_plant.damper), used for its inverse
    **values : the law's parameters, each a number in the range of its schema entry
    """

    #: Name by which nodes and the CLI select the law.
    name = None
    #: The Measurement fields the kernel reads; a node waits for these and no other.
    reads = ()
    #: The dataclass whose fields (sus_plant.schema.parameter) are its parameters, in the
    #: order of ``params``; config/controllers.yaml gives their values.
    Parameters = None
    #: Pairs (low, high) of parameters where low must not exceed high.
    ordered = ()
    #: True for a law designed on the vehicle: it is built as ``law(damper, vehicle, ...)``.
    needs_vehicle = False
    kernel = None

    def __init__(self, damper, **values):
        self.damper = damper
        parameters = schema(self.Parameters)
        unknown = sorted(set(values) - set(parameters))
        if unknown:
            raise ParameterError(f'unknown parameter(s) for {self.name}: {", ".join(unknown)}')
        missing = [key for key in parameters if key not in values]
        if missing:
            raise ParameterError(f'missing parameter(s) for {self.name}: {", ".join(missing)}')
        for key, spec in parameters.items():
            value = values[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not np.isfinite(value):
                raise ParameterError(f'{self.name}.{key} must be a finite number, got {value!r}')
            problem = spec.problem(value)
            if problem:
                raise ParameterError(f'{self.name}.{key} {problem}')
            setattr(self, key, float(value))
        for low, high in self.ordered:
            if values[low] > values[high]:
                raise ParameterError(f'{self.name}.{low} ({values[low]!r}) must not exceed '
                                     f'{self.name}.{high} ({values[high]!r})')
        self.params = np.array([values[key] for key in parameters], dtype=float)
        self._measured = np.empty((N_FIELDS, N_CORNERS))
        self._damping = np.empty(N_CORNERS)

    def reset(self):
        """Forget any internal state (none for memoryless laws)."""

    def damping(self, measurement, out=None):
        """Damping coefficient per corner [N s/m] for this measurement (into ``out``, an
        array of 8, if given)."""
        if out is None:
            out = np.empty(N_CORNERS)
        self.kernel(measurement.as_array(self._measured), self.params, out)
        return out

    def update(self, measurement, out=None):
        """Command for this measurement.

        With ``out`` (a Command of float arrays of 8) the command is written into it and
        nothing is allocated, as a 1 kHz loop needs.
        """
        if out is None:
            out = Command(current_A=np.empty(N_CORNERS), force_N=np.empty(N_CORNERS))
        rate = np.asarray(measurement.deflection_rate, float)
        damping = self.damping(measurement, self._damping)
        self.damper.current_for_damping(damping, rate, out.current_A)
        np.multiply(damping, rate, out=out.force_N)
        return out


@njit(cache=True, error_model='numpy')
def ratio_damping(demand_force, rate, damping_min, damping_max):
    """Damping [N s/m] that makes c * rate equal ``demand_force`` [N] where the damper can.

    Where demand and rate share a sign the ratio is clipped to [damping_min, damping_max];
    elsewhere (including rate = 0) the damper cannot push and gets damping_min.
    """
    if demand_force * rate > 0.0:
        return min(max(demand_force / rate, damping_min), damping_max)
    return damping_min
