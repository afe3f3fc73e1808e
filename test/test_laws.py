import numpy as np
import pytest

from sus.config import default_files, load_model, load_params, section
from sus_controller import LAWS, Measurement, make_law
from sus_controller.law import FIELDS
from sus_controller.laws.lqr import linear_model
from sus_plant import ParameterError

DAMPER, VEHICLE = load_model()[0].damper, load_model()[0].vehicle
CONTROLLERS = load_params(default_files('controllers'))


def make(name, **values):
    """Law ``name`` with the parameters of config/controllers.yaml but for ``values``."""
    defaults = {key: value for key, (value, _) in section(CONTROLLERS, name).items()}
    return make_law(name, DAMPER, VEHICLE, **{**defaults, **values})
# Corners 0-3: body velocity and extension rate of every sign combination; 4-7 the wheel.
BODY = np.array([0.2, 0.2, -0.2, -0.2, 0.0, 0.0, 0.1, 0.1])
WHEEL = np.array([0.1, 0.4, -0.3, 0.1, 0.3, -0.3, -0.2, 0.4])


def measurement():
    return Measurement(corner_velocity=BODY, wheel_velocity=WHEEL, deflection_rate=BODY - WHEEL)


def test_registry_has_all_laws():
    assert set(LAWS) == {'passive', 'onoff_skyhook', 'continuous_skyhook', 'groundhook',
                         'hybrid', 'add', 'sh_add', 'lqr'}


@pytest.mark.parametrize('name', sorted(LAWS))
def test_a_law_reads_its_fields_and_no_other(name):
    """With the fields it does not read NaN, a law commands what it commands with them set."""
    law = make(name)
    assert 'deflection_rate' in law.reads and set(law.reads) <= set(FIELDS)
    rng = np.random.default_rng(7)
    # Accelerations ten times the velocities: motion about 10 rad/s, as on the road.
    size = {field: 3.0 if field == 'corner_acceleration' else 0.3 for field in FIELDS}
    values = {field: rng.normal(0.0, size[field], 8) for field in FIELDS}
    full = law.update(Measurement(**values))
    read_only = law.update(Measurement(**{field: values[field] for field in law.reads}))
    assert np.all(np.isfinite(read_only.current_A))
    np.testing.assert_array_equal(read_only.current_A, full.current_A)
    np.testing.assert_array_equal(read_only.force_N, full.force_N)
    # And it does read each of them: new values of one change some corner's damping.
    if name == 'passive':
        return   # constant damping: the rate is read for the force demand only
    for field in law.reads:
        draws = [dict(values, **{field: rng.normal(0.0, size[field], 8)}) for _ in range(5)]
        assert any(not np.array_equal(law.damping(Measurement(**draw)),
                                      law.damping(Measurement(**values))) for draw in draws), \
            field


@pytest.mark.parametrize('damper_model', ['bingham', 'bouc_wen'])
@pytest.mark.parametrize('name', sorted(LAWS))
def test_an_update_into_a_given_command_is_the_same_command(name, damper_model):
    """What the controller node does (the command's own arrays filled) against what the
    offline tools do (a new Command each time), bit for bit, with the damper the node
    builds of either model."""
    from sus.config import build_model
    from sus_controller import Command

    params = load_params(default_files('vehicle'))
    params['damper.model'] = (damper_model, 'test')
    damper = build_model(params)[0].damper
    defaults = {key: value for key, (value, _) in section(CONTROLLERS, name).items()}
    law = make_law(name, damper, VEHICLE, **defaults)
    rng = np.random.default_rng(11)
    out = Command(current_A=np.empty(8), force_N=np.empty(8))
    for _ in range(20):
        sample = Measurement(**{field: rng.normal(0.0, 0.3, 8) for field in FIELDS})
        expected = law.update(sample)
        assert law.update(sample, out) is out
        np.testing.assert_array_equal(out.current_A, expected.current_A)
        np.testing.assert_array_equal(out.force_N, expected.force_N)
    np.testing.assert_array_equal(
        expected.current_A, damper.current_for_damping(law.damping(sample), sample.deflection_rate))


def test_measurement_array_rows_follow_fields():
    values = {field: np.full(8, float(row)) for row, field in enumerate(FIELDS)}
    np.testing.assert_array_equal(Measurement(**values).as_array(),
                                  np.repeat(np.arange(len(FIELDS), dtype=float)[:, None], 8, 1))
    assert np.all(np.isnan(Measurement().corner_acceleration))
    with pytest.raises(TypeError):
        Measurement(BODY, WHEEL, BODY - WHEEL)   # keyword only: no silent reordering


def test_passive_is_constant_damping():
    command = make('passive', damping_N_s_per_m=14500.0).update(measurement())
    np.testing.assert_allclose(command.force_N, 14500.0 * (BODY - WHEEL))
    np.testing.assert_allclose(DAMPER.steady_force(command.current_A, BODY - WHEEL),
                               command.force_N, rtol=1e-12, atol=1e-9)


def test_onoff_skyhook_signs():
    law = make('onoff_skyhook')
    c = law.damping(measurement())
    rate = BODY - WHEEL   # [0.1, -0.2, 0.1, -0.3, -0.3, 0.3, 0.3, -0.3]
    engaged = BODY * rate > 0
    np.testing.assert_array_equal(engaged, [True, False, False, True, False, False, True, False])
    np.testing.assert_allclose(c, np.where(engaged, 29000.0, 1500.0))


def test_continuous_skyhook_makes_the_skyhook_force_where_it_can():
    law = make('continuous_skyhook')
    m = Measurement(corner_velocity=np.array([0.2, 0.2, -0.2, -0.2, 0.5, 0.01, 0.1, 0.0]),
                    deflection_rate=np.array([0.4, -0.1, -0.4, 0.1, 0.2, 0.5, 0.0, 0.2]))
    c = law.damping(m)
    # v_s v_r > 0 and ratio in range: c v_r = c_sky v_s exactly.
    assert c[0] * 0.4 == pytest.approx(44000.0 * 0.2)
    assert c[2] * -0.4 == pytest.approx(44000.0 * -0.2)
    assert c[1] == 1500.0 and c[3] == 1500.0   # opposite signs
    assert c[4] == 44000.0                     # ratio above c_max: clipped
    assert c[5] == 1500.0                      # ratio below c_min: clipped
    assert c[6] == 1500.0 and c[7] == 1500.0   # zero rate / zero body velocity


def test_groundhook_signs():
    law = make('groundhook', groundhook_gain_N_s_per_m=20000.0)
    m = Measurement(wheel_velocity=np.array([-0.1, 0.1, -0.1, 0.1, 0, 0, 0, 0]),
                    deflection_rate=np.array([0.2, 0.2, -0.2, -0.2, 0.1, 0.1, 0.1, 0.1]))
    c = law.damping(m)
    # -v_u v_r > 0 engages: wheel moving down while extending pulls it back up.
    assert c[0] * 0.2 == pytest.approx(20000.0 * 0.1)
    assert c[3] * -0.2 == pytest.approx(-20000.0 * 0.1)
    assert c[1] == 1500.0 and c[2] == 1500.0 and np.all(c[4:] == 1500.0)


def test_hybrid_blends_and_reduces_to_its_ends():
    m = measurement()
    sky = make('continuous_skyhook', skyhook_gain_N_s_per_m=30000.0)
    ground = make('groundhook', groundhook_gain_N_s_per_m=30000.0)
    np.testing.assert_allclose(
        make('hybrid', alpha=1.0, gain_N_s_per_m=30000.0).damping(m), sky.damping(m))
    np.testing.assert_allclose(
        make('hybrid', alpha=0.0, gain_N_s_per_m=30000.0).damping(m),
        ground.damping(m))
    half = make('hybrid', alpha=0.5, gain_N_s_per_m=30000.0).damping(m)
    assert np.all(half >= 1500.0) and np.all(half <= 44000.0)
    # Corner 0: both parts engaged (v_s v_r > 0 and -v_u v_r < 0 -> only sky) : 0.5 * sky.
    assert half[0] * 0.1 == pytest.approx(max(1500.0 * 0.1, 0.5 * 30000.0 * 0.2))


@pytest.mark.parametrize('name, params, message', [
    ('passive', {'damping_N_s_per_m': -1.0},
     'passive.damping_N_s_per_m must be in \\[0, 1e\\+06\\]'),
    ('continuous_skyhook', {'skyhook_gain_N_s_per_m': 2e6}, 'must be in \\[0, 1e\\+06\\]'),
    ('passive', {'damping_N_s_per_m': float('nan')}, 'passive.damping_N_s_per_m must be a finite'),
    ('onoff_skyhook', {'damping_low_N_s_per_m': 5e4}, 'must not exceed'),
    ('continuous_skyhook', {'skyhook_gain_N_s_per_m': 'x'}, 'must be a finite number'),
    ('hybrid', {'alpha': 1.5}, 'hybrid.alpha must be in \\[0, 1\\]'),
    ('passive', {'gain': 1.0}, 'unknown parameter.*gain'),
    ('add', {'damping_min_N_s_per_m': 5e4}, 'add.damping_min_N_s_per_m .* must not exceed'),
    ('sh_add', {'switching_frequency_rad_per_s': 0.0},
     'sh_add.switching_frequency_rad_per_s must be in \\[0.1, 1000\\]'),
    ('lqr', {'force_scale_N': -1.0}, 'lqr.force_scale_N must be in \\[1, 1e\\+07\\]'),
    ('lqr', {'deflection_scale_m': float('inf')}, 'lqr.deflection_scale_m must be a finite'),
    ('mpc', {}, 'law must be one of'),
])
def test_bad_law_parameters(name, params, message):
    with pytest.raises(ParameterError, match=message):
        make(name, **params)


def test_lqr_needs_the_vehicle():
    with pytest.raises(ParameterError, match='lqr is designed on the vehicle model'):
        make_law('lqr', DAMPER)


# Corners 0-3 of the ADD cases: acceleration and extension rate of every sign combination;
# 4: zero acceleration, 5: zero rate.
ACCELERATION = np.array([2.0, 2.0, -2.0, -2.0, 0.0, 1.0, 0.5, -0.5])
RATE = np.array([0.1, -0.1, 0.1, -0.1, 0.1, 0.0, 0.3, 0.3])


def test_add_signs():
    law = make('add', damping_min_N_s_per_m=1000.0, damping_max_N_s_per_m=30000.0)
    c = law.damping(Measurement(corner_acceleration=ACCELERATION, deflection_rate=RATE))
    # a_s v_r > 0: the body accelerates the way the suspension extends; damping opposes it.
    np.testing.assert_array_equal(c, [30000.0, 1000.0, 1000.0, 30000.0, 1000.0, 1000.0,
                                      30000.0, 1000.0])


def test_sh_add_switches_between_skyhook_and_add_on_frequency():
    alpha = 10.0
    law = make('sh_add', switching_frequency_rad_per_s=alpha,
                   damping_min_N_s_per_m=1000.0, damping_max_N_s_per_m=30000.0)
    # The same motion at omega = |a| / |v|: corners 0-3 slow (5 rad/s), 4-7 fast (20 rad/s),
    # velocity and acceleration of opposite signs so that the two rules disagree.
    velocity = np.array([0.2, 0.2, -0.2, -0.2, 0.2, 0.2, -0.2, -0.2])
    acceleration = -np.array([5.0, 5.0, 5.0, 5.0, 20.0, 20.0, 20.0, 20.0]) * velocity
    rate = np.array([0.1, -0.1, 0.1, -0.1, 0.1, -0.1, 0.1, -0.1])
    c = law.damping(Measurement(corner_velocity=velocity, corner_acceleration=acceleration,
                                deflection_rate=rate))
    skyhook = velocity * rate > 0
    add = acceleration * rate > 0
    np.testing.assert_array_equal(skyhook[:4], ~add[:4])
    np.testing.assert_array_equal(c[:4], np.where(skyhook[:4], 30000.0, 1000.0))
    np.testing.assert_array_equal(c[4:], np.where(add[4:], 30000.0, 1000.0))
    # At exactly alpha the skyhook rule holds (a^2 - alpha^2 v^2 <= 0).
    on_edge = law.damping(Measurement(corner_velocity=velocity,
                                      corner_acceleration=-alpha * velocity,
                                      deflection_rate=rate))
    np.testing.assert_array_equal(on_edge, np.where(skyhook, 30000.0, 1000.0))


def test_sh_add_reduces_to_its_ends():
    """The highest alpha is on-off skyhook, the lowest ADD (on motion within both)."""
    rng = np.random.default_rng(3)
    m = Measurement(corner_velocity=rng.normal(0, 0.2, 8), deflection_rate=rng.normal(0, 0.2, 8),
                    corner_acceleration=rng.normal(0, 2.0, 8))
    bounds = {'damping_min_N_s_per_m': 1500.0, 'damping_max_N_s_per_m': 29000.0}
    sky = make('onoff_skyhook', damping_low_N_s_per_m=1500.0,
                   damping_high_N_s_per_m=29000.0)
    add = make('add', **bounds)
    np.testing.assert_array_equal(
        make('sh_add', switching_frequency_rad_per_s=1000.0, **bounds).damping(m),
        sky.damping(m))
    np.testing.assert_array_equal(
        make('sh_add', switching_frequency_rad_per_s=0.1, **bounds).damping(m),
        add.damping(m))


def test_lqr_gain_stabilises_the_linear_model():
    law = make('lqr')
    a, b = linear_model(VEHICLE)
    # Undamped: every mode on the imaginary axis; with the LQR force all decay.
    assert np.max(np.abs(np.linalg.eigvals(a).real)) < 1e-6
    assert np.max(np.linalg.eigvals(a - b @ law.state_gain).real) < -0.5


def test_lqr_kernel_applies_the_gain_and_clips():
    law = make('lqr', damping_min_N_s_per_m=1000.0,
                   damping_max_N_s_per_m=30000.0)
    rng = np.random.default_rng(5)
    # A rigid-body motion (corners from heave, pitch, roll) and independent wheels.
    body, body_rate = rng.normal(0, 0.02, 3), rng.normal(0, 0.1, 3)
    wheel, wheel_rate = rng.normal(0, 0.01, 8), rng.normal(0, 0.1, 8)
    geometry = VEHICLE.corner_geometry
    m = Measurement(corner_displacement=geometry @ body, corner_velocity=geometry @ body_rate,
                    wheel_displacement=wheel, wheel_velocity=wheel_rate,
                    deflection_rate=np.array([0.2, -0.2, 0.2, -0.2, 1e-4, -1e-4, 0.0, 0.3]))
    demand = -law.state_gain @ np.concatenate([body, wheel, body_rate, wheel_rate])
    rate = m.deflection_rate
    expected = np.where(demand * rate > 0, np.clip(demand / np.where(rate == 0, 1, rate),
                                                   1000.0, 30000.0), 1000.0)
    np.testing.assert_allclose(law.damping(m), expected, rtol=1e-9)
    # The cases were not all one sign: the demand is realised, refused and clipped.
    assert np.any(demand * rate < 0) and np.any(demand * rate > 0)
    assert np.any(expected == 30000.0)
