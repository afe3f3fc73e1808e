"""Magnetorheological damper models: coil current and stroke velocity to force.

Sign convention: v = d/dt (z_body_corner - z_wheel) is the extension rate [m/s]; the damper
force f resists it, so a passive damper gives f = c v.

The plant integrates dampers whose force is a state that lags a force set by the damper
model, tau df/dt = F - f:

- ``bingham``: F = f_ss(I, v) = c(I) v + f_y(I) tanh(v / v_y) at the commanded current I;
- ``bouc_wen``: F = c0(u) v + alpha(u) z (Spencer et al. 1997), where the coil current u
  lags the commanded one, tau_coil du/dt = I - u, and z is the hysteretic deformation,
  dz/dt = v - gamma |v| z |z| - beta v z^2. u and z are states of the model.

A damper model gives the compiled kernels its ``kernel_params`` (layout below). Every
model's array starts with a Bingham map: the plant's damper for ``bingham``, the nominal
map whose inverse the controllers use for every model.
"""

from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from sus_plant.corners import N_CORNERS
from sus_plant.params import ParameterError
from sus_plant.schema import Parameter, parameter, schema

# Layout of kernel_params: the Bingham map and the model's code, then the Bouc-Wen entries.
DAMPING_MIN, DAMPING_MAX, CURRENT_MAX, YIELD_FORCE_MAX, YIELD_VELOCITY, TIME_CONSTANT, MODEL = \
    range(7)
(COIL_TIME_CONSTANT, HYSTERETIC_DAMPING_MIN, HYSTERETIC_DAMPING_MAX, ALPHA_MIN, ALPHA_MAX, GAMMA,
 BETA) = range(7, 14)
# Codes of the models in kernel_params[MODEL].
BINGHAM, BOUC_WEN = 0, 1


@njit(cache=True, error_model='numpy')
def bingham_coefficient(current, params):
    """(damping [N s/m], yield force [N]) of the Bingham map at coil current [A]."""
    fraction = current / params[CURRENT_MAX]
    damping = params[DAMPING_MIN] + (params[DAMPING_MAX] - params[DAMPING_MIN]) * fraction
    return damping, params[YIELD_FORCE_MAX] * fraction


@njit(cache=True, error_model='numpy')
def bingham_coefficients(current, params, damping, yield_force):
    """Fill damping [N s/m] and yield force [N] per corner for coil currents [A]."""
    for i in range(current.shape[0]):
        damping[i], yield_force[i] = bingham_coefficient(current[i], params)


@njit(cache=True, error_model='numpy')
def steady_force(damping, yield_force, velocity, yield_velocity):
    """f_ss = c v + f_y tanh(v / v_y) [N] for one corner."""
    force = damping * velocity
    if yield_force != 0.0:
        force += yield_force * np.tanh(velocity / yield_velocity)
    return force


@njit(cache=True, error_model='numpy')
def bouc_wen_force(coil_current, hysteresis, velocity, params):
    """c0(u) v + alpha(u) z [N] for one corner at coil current u [A], z [m], v [m/s]."""
    fraction = coil_current / params[CURRENT_MAX]
    damping = (params[HYSTERETIC_DAMPING_MIN]
               + (params[HYSTERETIC_DAMPING_MAX] - params[HYSTERETIC_DAMPING_MIN]) * fraction)
    alpha = params[ALPHA_MIN] + (params[ALPHA_MAX] - params[ALPHA_MIN]) * fraction
    return damping * velocity + alpha * hysteresis


@njit(cache=True, error_model='numpy')
def hysteresis_rate(hysteresis, velocity, params):
    """dz/dt = v - gamma |v| z |z| - beta v z^2 [m/s] (Bouc-Wen with A = 1, n = 2)."""
    z = hysteresis
    return (velocity * (1.0 - params[BETA] * z * z)
            - params[GAMMA] * abs(velocity) * z * abs(z))


@njit(cache=True, error_model='numpy')
def bingham_current_for_damping(damping, velocity, params, current):
    """Fill ``current`` [A] so that f_ss(I, v) = damping * v, clipped to [0, I_max].

    f_ss grows with I by v g(v) per ampere, g(v) = (c_max - c_min) / I_max
    + (f_y,max / I_max) tanh(v / v_y) / v, which has the finite limit f_y,max / (I_max v_y)
    in its second term at v = 0: no division by the velocity.
    """
    per_ampere_viscous = (params[DAMPING_MAX] - params[DAMPING_MIN]) / params[CURRENT_MAX]
    per_ampere_yield = params[YIELD_FORCE_MAX] / params[CURRENT_MAX]
    for i in range(damping.shape[0]):
        per_ampere = per_ampere_viscous
        if per_ampere_yield > 0.0:
            ratio = velocity[i] / params[YIELD_VELOCITY]
            tanh_over_ratio = 1.0 if abs(ratio) < 1e-6 else np.tanh(ratio) / ratio
            per_ampere += per_ampere_yield * tanh_over_ratio / params[YIELD_VELOCITY]
        value = (damping[i] - params[DAMPING_MIN]) / per_ampere
        current[i] = min(max(value, 0.0), params[CURRENT_MAX])


def _check(damper, names, low, strict=True):
    """Raise if any of ``names`` is not finite and above (``strict``) or at least ``low``."""
    for name in names:
        value = getattr(damper, name)
        if not np.isfinite(value) or value < low or (strict and value == low):
            bound = '>' if strict else '>='
            raise ParameterError(f'damper.{name} must be finite and {bound} {low:g}, '
                                 f'got {value!r}')


def _check_order(damper, low_name, high_name, strict):
    """Raise unless ``high_name`` exceeds (``strict``) or equals at least ``low_name``."""
    low, high = getattr(damper, low_name), getattr(damper, high_name)
    if high > low or (not strict and high == low):
        return
    relation, failed = ('exceed', '<=') if strict else ('be at least', '<')
    raise ParameterError(f'damper.{high_name} must {relation} {low_name} '
                         f'({high!r} {failed} {low!r})')


def _frozen(values):
    array = np.array(values, dtype=float)
    array.flags.writeable = False
    return array


@dataclass(frozen=True, kw_only=True)
class BinghamKeys:
    """The parameters of the Bingham map and of the force lag, which every model has: the
    plant's damper for ``bingham``, the map the controllers invert for every model."""

    time_constant_s: float = parameter(
        's', (0.0, 1.0), 'first-order lag tau of the damper force (the paper: 1 ms)')
    current_max_A: float = parameter(
        'A', (0.0, 10.0), 'coil current limit I_max; commands must be in [0, I_max] '
        '(MR damper coils take 1-5 A)')
    damping_min_N_s_per_m: float = parameter('N s/m', (0.0, 1e6), 'viscous damping at 0 A')
    damping_max_N_s_per_m: float = parameter(
        'N s/m', (0.0, 1e6), 'viscous damping at the current limit')
    yield_force_max_N: float = parameter(
        'N', (0.0, 1e6), 'field-induced yield force at the current limit; 0: purely viscous')
    yield_velocity_m_per_s: float = parameter(
        'm/s', (0.0, 10.0), 'velocity v_y over which the yield force builds up')
    coil_resistance_ohm: float = parameter(
        'ohm', (0.0, 1000.0), 'resistance R of the damper coil, for its power I^2 R')


@dataclass(frozen=True, kw_only=True)
class BinghamDamper(BinghamKeys):
    """Bingham MR damper with a first-order force lag.

    Steady-state force at coil current I [A] and extension rate v [m/s]::

        f_ss(I, v) = c(I) v + f_y(I) tanh(v / v_y)
        c(I)   = c_min + (c_max - c_min) I / I_max
        f_y(I) = f_y_max I / I_max

    and the force follows it with time constant tau: tau df/dt = f_ss - f. Its parameters
    are those of BinghamKeys.
    """

    #: Decay rates [1/s] of the states the damper adds per corner to the model (none).
    internal_decay_rates_per_s = ()

    def __post_init__(self):
        _check(self, ('time_constant_s', 'current_max_A', 'damping_min_N_s_per_m',
                      'yield_velocity_m_per_s', 'coil_resistance_ohm'), 0.0)
        _check(self, ('yield_force_max_N',), 0.0, strict=False)
        _check_order(self, 'damping_min_N_s_per_m', 'damping_max_N_s_per_m', strict=True)
        object.__setattr__(self, 'kernel_params', _frozen(
            [self.damping_min_N_s_per_m, self.damping_max_N_s_per_m, self.current_max_A,
             self.yield_force_max_N, self.yield_velocity_m_per_s, self.time_constant_s,
             BINGHAM]))

    @property
    def nominal(self):
        """The Bingham map the controllers invert: this damper itself."""
        return self

    @property
    def decay_rate_per_s(self):
        """Rate 1/tau of the linear stiff part of the force lag [1/s]."""
        return 1.0 / self.time_constant_s

    def steady_force(self, current, velocity):
        """Steady-state force f_ss(I, v) [N] per corner for currents [A] and extension rates
        [m/s], each a scalar or 8 values."""
        current, velocity = _corner_arrays(current, velocity)
        damping, yield_force = np.empty(N_CORNERS), np.empty(N_CORNERS)
        bingham_coefficients(current, self.kernel_params, damping, yield_force)
        return np.array([steady_force(c, f, v, self.yield_velocity_m_per_s)
                         for c, f, v in zip(damping, yield_force, velocity, strict=True)])

    def current_for_damping(self, damping, velocity, out=None):
        """Current [A] that makes f_ss equal ``damping * velocity``, clipped to [0, I_max]
        (into ``out``, an array of 8, if given: nothing allocated).

        Well defined at v = 0 (the limit v -> 0 is taken), so laws that decide a damping
        coefficient never divide by the velocity.
        """
        current = np.empty(N_CORNERS) if out is None else out
        bingham_current_for_damping(np.asarray(damping, dtype=float),
                                    np.asarray(velocity, dtype=float), self.kernel_params, current)
        return current

    def current_for_force(self, force, velocity):
        """Current [A] whose steady force at ``velocity`` [m/s] is nearest ``force`` [N].

        A force the damper cannot make (opposite in sign to the velocity, or beyond what
        I_max gives) maps to the nearest bound; at v = 0 no current makes any force and 0 A
        is returned.
        """
        force = np.asarray(force, dtype=float)
        velocity = np.asarray(velocity, dtype=float)
        moving = velocity != 0.0
        damping = np.where(moving, force / np.where(moving, velocity, 1.0), 0.0)
        return np.where(moving, self.current_for_damping(damping, velocity), 0.0)


@dataclass(frozen=True, kw_only=True)
class BoucWenDamper(BinghamKeys):
    """MR damper after Spencer et al. (1997): Bouc-Wen hysteresis, coil lag, force lag.

    With u the coil current [A], which lags the commanded current I, and z the hysteretic
    deformation [m]::

        tau_coil du/dt = I - u
        dz/dt = v - gamma |v| z |z| - beta v z^2
        F = c0(u) v + alpha(u) z,    tau df/dt = F - f
        c0(u)    = c0_min + (c0_max - c0_min) u / I_max
        alpha(u) = alpha_min + (alpha_max - alpha_min) u / I_max

    This is Spencer's Bouc-Wen model with n = 2, his current-dependent coefficients and his
    first-order filter on the coil's input, with the hysteretic variable scaled so that
    A = 1 (his A, gamma, beta, alpha become 1, gamma A, beta A, alpha A). At constant
    velocity z saturates at +-z_y, z_y = 1 / sqrt(gamma + beta), after a stroke of a few z_y:
    the force is then c0 v + alpha z_y sign(v), a Bingham plastic (``steady_force``).

    The controllers do not see this model: ``nominal`` is the Bingham damper of the same
    ``time_constant_s``, ``current_max_A``, ``damping_*``, ``yield_*`` keys, whose inverse
    ``current_for_damping`` and ``current_for_force`` give. Its parameters are those of
    BinghamKeys (the force lag, the current limit, the nominal map, the coil's resistance)
    and these.
    """

    coil_time_constant_s: float = parameter(
        's', (0.0, 1.0), 'bouc_wen: lag tau_coil of the coil current behind the command '
        '(real MR dampers: 10-20 ms)')
    hysteretic_damping_min_N_s_per_m: float = parameter(
        'N s/m', (0.0, 1e6), 'bouc_wen: viscous coefficient c0 at 0 A')
    hysteretic_damping_max_N_s_per_m: float = parameter(
        'N s/m', (0.0, 1e6), 'bouc_wen: viscous coefficient c0 at the current limit')
    alpha_min_N_per_m: float = parameter(
        'N/m', (0.0, 1e9), 'bouc_wen: hysteretic stiffness alpha at 0 A')
    alpha_max_N_per_m: float = parameter(
        'N/m', (0.0, 1e9), 'bouc_wen: hysteretic stiffness alpha at the current limit')
    gamma_per_m2: float = parameter(
        '1/m^2', (0.0, 1e12), 'bouc_wen: loop shape gamma; z saturates at '
        'z_y = 1/sqrt(gamma + beta) (1e12: z_y of 1 um)')
    beta_per_m2: float = parameter('1/m^2', (0.0, 1e12), 'bouc_wen: loop shape beta')

    def __post_init__(self):
        nominal = BinghamDamper(**{f.name: getattr(self, f.name) for f in fields(BinghamKeys)})
        _check(self, ('coil_time_constant_s',), 0.0)
        _check(self, ('hysteretic_damping_min_N_s_per_m', 'alpha_min_N_per_m', 'gamma_per_m2',
                      'beta_per_m2'), 0.0, strict=False)
        _check_order(self, 'hysteretic_damping_min_N_s_per_m',
                     'hysteretic_damping_max_N_s_per_m', strict=False)
        _check_order(self, 'alpha_min_N_per_m', 'alpha_max_N_per_m', strict=False)
        if not self.gamma_per_m2 + self.beta_per_m2 > 0.0:
            raise ParameterError('damper.gamma_per_m2 + beta_per_m2 must be > 0 (the '
                                 'hysteresis must saturate), got 0')
        object.__setattr__(self, 'nominal', nominal)
        params = list(nominal.kernel_params)
        params[MODEL] = BOUC_WEN
        object.__setattr__(self, 'kernel_params', _frozen(params + [
            self.coil_time_constant_s, self.hysteretic_damping_min_N_s_per_m,
            self.hysteretic_damping_max_N_s_per_m, self.alpha_min_N_per_m,
            self.alpha_max_N_per_m, self.gamma_per_m2, self.beta_per_m2]))

    @property
    def internal_decay_rates_per_s(self):
        """Decay rates [1/s] of the states the damper adds per corner, in their order in the
        state vector: the coil current u (1 / tau_coil) and z (none)."""
        return (1.0 / self.coil_time_constant_s, 0.0)

    @property
    def decay_rate_per_s(self):
        """Rate 1/tau of the linear stiff part of the force lag [1/s]."""
        return 1.0 / self.time_constant_s

    @property
    def yield_deformation_m(self):
        """z_y = 1 / sqrt(gamma + beta) [m], the value at which z saturates."""
        return 1.0 / np.sqrt(self.gamma_per_m2 + self.beta_per_m2)

    def steady_force(self, current, velocity):
        """Force [N] per corner at constant coil current [A] and extension rate [m/s] once z
        has saturated: c0(I) v + alpha(I) z_y sign(v). Scalars or 8 values each."""
        current, velocity = _corner_arrays(current, velocity)
        hysteresis = np.sign(velocity) * self.yield_deformation_m
        return np.array([bouc_wen_force(i, z, v, self.kernel_params)
                         for i, z, v in zip(current, hysteresis, velocity, strict=True)])

    def current_for_damping(self, damping, velocity, out=None):
        """The nominal (Bingham) inverse: see BinghamDamper.current_for_damping."""
        return self.nominal.current_for_damping(damping, velocity, out)

    def current_for_force(self, force, velocity):
        """The nominal (Bingham) inverse: see BinghamDamper.current_for_force."""
        return self.nominal.current_for_force(force, velocity)


DAMPER_MODELS = {'bingham': BinghamDamper, 'bouc_wen': BoucWenDamper}
#: The damper section of config/vehicle.yaml: the model's name, then every model's keys.
DAMPER_SCHEMA = {
    'model': Parameter(str, None, None, 'MR damper model of the plant; the controllers '
                       'invert the bingham map of the same keys', choices=tuple(DAMPER_MODELS)),
    **schema(BoucWenDamper)}


def make_damper(model, **params):
    """Build the damper model named ``model`` from its parameters.

    The damper section of config/vehicle.yaml holds the parameters of every model, so that
    one key switches between them: each model takes its own and leaves the others'.
    """
    if model not in DAMPER_MODELS:
        raise ParameterError(f'damper.model must be one of {sorted(DAMPER_MODELS)}, '
                             f'got {model!r}')
    known = {f.name for factory in DAMPER_MODELS.values() for f in fields(factory)}
    unknown = sorted(set(params) - known)
    if unknown:
        raise ParameterError(f'unknown damper parameter(s): {", ".join(unknown)}')
    factory = DAMPER_MODELS[model]
    own = {f.name for f in fields(factory)}
    return factory(**{name: value for name, value in params.items() if name in own})


def _corner_arrays(*values):
    return tuple(np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=float),
                                                      (N_CORNERS,))) for v in values)
