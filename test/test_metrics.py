"""ride_metrics on runs whose signals have known values, and on a real simulation."""

import numpy as np
import pytest

from sus.metrics import absorbed_power, ap_response, ride_metrics, rms, wk_response
from sus.simulation import Run, simulate
from sus_plant.model import HEAVE

FS_HZ = 1000.0
START_S = 10.0  # leaves the Wk filter 10 s to settle; the 20 s after hold whole periods
DURATION_S = 30.0

# Synthetic signals, all sampled at their peaks and over whole periods after START_S.
HEAVE_M, PITCH_RAD, ROLL_RAD = 0.02, 0.01, 0.004              # 1 Hz, 2 Hz, 0.5 Hz
PITCH_RATE, ROLL_RATE = 0.03, 0.02                            # 2 Hz, 0.5 Hz [rad/s]
CG_M_PER_S2, CG_HZ = 1.5, 5.0
PITCH_ACCELERATION, ROLL_ACCELERATION = 0.6, -0.25            # 3 Hz sine, constant
NTF_AMPLITUDE, NTF_OFFSET = 1.0, 0.05 * (np.arange(8) - 3.5)    # 1 Hz, phases k/8 period
DEFLECTION_M = 0.01 * np.arange(1, 9) * (-1.0) ** np.arange(8)  # 2 Hz
TRAVEL_LIMIT_M, COIL_OHM = 0.2, 3.5
CURRENT_A = 0.25 * np.arange(1, 9)                            # held, one per damper


def synthetic_run(disturbed_until_s=0.0):
    """A Run with the signals above; before ``disturbed_until_s`` every channel is spiked."""
    t = np.arange(int(DURATION_S * FS_HZ)) / FS_HZ
    w = 2.0 * np.pi * t[:, None]
    ones = np.ones((t.size, 8))
    body_position = np.column_stack([HEAVE_M * np.sin(w[:, 0]), PITCH_RAD * np.sin(2.0 * w[:, 0]),
                                     ROLL_RAD * np.cos(0.5 * w[:, 0])])
    body_velocity = np.column_stack([np.zeros(t.size), PITCH_RATE * np.cos(2.0 * w[:, 0]),
                                     ROLL_RATE * np.sin(0.5 * w[:, 0])])
    body_acceleration = np.column_stack([CG_M_PER_S2 * np.sin(CG_HZ * w[:, 0]),
                                         PITCH_ACCELERATION * np.sin(3.0 * w[:, 0]),
                                         np.full(t.size, ROLL_ACCELERATION)])
    outputs = {
        'body_position': body_position,
        'body_velocity': body_velocity,
        'body_acceleration': body_acceleration,
        'normalised_tyre_force': (1.0 + NTF_OFFSET
                                  + NTF_AMPLITUDE * np.sin(w + 2.0 * np.pi * np.arange(8) / 8)),
        'deflection': DEFLECTION_M * np.sin(2.0 * w),
    }
    spiked = (t >= 0.5) & (t < disturbed_until_s)
    for value in outputs.values():
        value[spiked] += 50.0
    current = CURRENT_A * ones
    current[-1] = np.nan  # as in a recording, whose last state no command answers
    return Run(t, 0.0 * ones, outputs, current, 0.0 * ones)


def lift_fraction():
    """Share of time each wheel's NTF = 1 + offset + A sin spends below 0.1, averaged."""
    level = np.clip((0.1 - 1.0 - NTF_OFFSET) / NTF_AMPLITUDE, -1.0, 1.0)
    return float(np.mean(0.5 + np.arcsin(level) / np.pi))


def expected_metrics():
    window_s = DURATION_S - START_S
    a_w = CG_M_PER_S2 * wk_response(CG_HZ)  # amplitude of the settled weighted sine
    return {
        'cg_acceleration_rms_m_per_s2': CG_M_PER_S2 / np.sqrt(2.0),
        'pitch_acceleration_rms_rad_per_s2': PITCH_ACCELERATION / np.sqrt(2.0),
        'roll_acceleration_rms_rad_per_s2': abs(ROLL_ACCELERATION),
        'pitch_rms_rad': PITCH_RAD / np.sqrt(2.0),
        'roll_rms_rad': ROLL_RAD / np.sqrt(2.0),
        'pitch_rate_rms_rad_per_s': PITCH_RATE / np.sqrt(2.0),
        'roll_rate_rms_rad_per_s': ROLL_RATE / np.sqrt(2.0),
        'peak_body_displacement_m': HEAVE_M,
        'peak_cg_acceleration_m_per_s2': CG_M_PER_S2,
        'peak_pitch_rad': PITCH_RAD,
        'peak_roll_rad': ROLL_RAD,
        # the extremes over all wheels, on different wheels
        'ntf_min': 1.0 + NTF_OFFSET.min() - NTF_AMPLITUDE,
        'ntf_max': 1.0 + NTF_OFFSET.max() + NTF_AMPLITUDE,
        'ntf_range': NTF_OFFSET.max() - NTF_OFFSET.min() + 2.0 * NTF_AMPLITUDE,
        'suspension_travel_max_m': np.abs(DEFLECTION_M).max(),
        'suspension_travel_rms_m': np.sqrt(np.mean(DEFLECTION_M ** 2) / 2.0),
        'wk_rms_m_per_s2': a_w / np.sqrt(2.0),
        'vdv_m_per_s1_75': a_w * (3.0 * window_s / 8.0) ** 0.25,
        'crest_factor': np.sqrt(2.0),
        'absorbed_power_W': CG_M_PER_S2 ** 2 / 2.0 * ap_response(CG_HZ),
        'tyre_lift_fraction': lift_fraction(),
        'travel_limit_fraction': np.abs(DEFLECTION_M).max() / TRAVEL_LIMIT_M,
        'coil_power_W': COIL_OHM * np.sum(CURRENT_A ** 2),
    }


# The unweighted values are exact up to rounding. The weighted ones carry the digital
# filters' gain errors at 5 Hz (< 1e-4, see test_iso2631 and test_absorbed_power) and, for
# the crest factor, the peak of the phase-shifted sine falling between samples
# (1 - cos(pi/200) ~ 1.2e-4). The tyre-lift share counts samples, 1000 a period: each
# stretch below 0.1 may gain or lose one.
TOLERANCE = {'wk_rms_m_per_s2': 3e-4, 'vdv_m_per_s1_75': 3e-4, 'crest_factor': 3e-4,
             'absorbed_power_W': 3e-4, 'tyre_lift_fraction': 1e-3 / lift_fraction()}


@pytest.mark.parametrize('disturbed_until_s', [0.0, 2.0], ids=['clean', 'spiked before start'])
def test_metrics_of_known_signals(disturbed_until_s):
    metrics = ride_metrics(synthetic_run(disturbed_until_s), start_s=START_S,
                           travel_limit_m=TRAVEL_LIMIT_M, coil_resistance_ohm=COIL_OHM)
    expected = expected_metrics()
    assert metrics.keys() == expected.keys()
    for name, value in expected.items():
        assert metrics[name] == pytest.approx(value, rel=TOLERANCE.get(name, 1e-12),
                                              abs=1e-15), name


def test_travel_and_coil_metrics_need_their_parameters():
    metrics = ride_metrics(synthetic_run(), start_s=START_S)
    assert metrics.keys() == expected_metrics().keys() - {'travel_limit_fraction',
                                                          'coil_power_W'}


def test_run_without_known_currents_has_no_coil_power():
    run = synthetic_run()
    run.current_A[:] = np.nan
    with pytest.raises(ValueError, match=r'current_A holds no sample with all currents known'):
        ride_metrics(run, coil_resistance_ohm=COIL_OHM)


def test_samples_before_start_are_left_out():
    run = synthetic_run(disturbed_until_s=2.0)
    assert ride_metrics(run)['peak_pitch_rad'] == pytest.approx(50.0 + PITCH_RAD, rel=1e-3)
    assert ride_metrics(run, start_s=2.0)['peak_pitch_rad'] == pytest.approx(PITCH_RAD)


def test_metrics_of_a_passive_run_over_a_step(model, options, law, road):
    run = simulate(model, law('passive'), road('step'), 2.0, **options)
    metrics = ride_metrics(run)
    assert all(type(value) is float and np.isfinite(value) for value in metrics.values())
    cg = run['body_acceleration'][:, HEAVE]
    assert metrics['cg_acceleration_rms_m_per_s2'] == pytest.approx(np.sqrt(np.mean(cg ** 2)))
    assert metrics['absorbed_power_W'] == pytest.approx(absorbed_power(cg, FS_HZ), rel=1e-12)
    ntf = run['normalised_tyre_force']
    assert metrics['ntf_range'] == pytest.approx(ntf.max() - ntf.min())
    # A step bump loads the tyres above static and then unloads them.
    assert metrics['ntf_min'] < 1.0 < metrics['ntf_max']
    assert metrics['crest_factor'] > np.sqrt(2.0)  # a shock, not a steady vibration


def test_start_after_the_last_sample_is_rejected():
    with pytest.raises(ValueError, match=r'start_s must not be later than the last sample at '
                                         r'29\.999 s, got 31'):
        ride_metrics(synthetic_run(), start_s=31.0)


def test_run_with_a_single_sample_is_rejected():
    run = synthetic_run()
    short = Run(run.time_s[:1], run.road_m[:1], run.outputs, run.current_A[:1], run.force_N[:1])
    with pytest.raises(ValueError, match=r'time_s must be 1-D with at least 2 samples, got shape'):
        ride_metrics(short)


def test_a_run_that_lost_samples_is_refused_naming_the_gap():
    run = synthetic_run()
    keep = np.r_[0:1000, 1033:run.time_s.size]      # 33 samples lost after 0.999 s
    gappy = Run(run.time_s[keep], run.road_m[keep], {k: v[keep] for k, v in run.outputs.items()},
                run.current_A[keep], run.force_N[keep])
    with pytest.raises(ValueError, match=r'evenly spaced: 1 of 29966 steps differ from the '
                                         r'median 1 ms, the worst 34 ms after 0\.999 s'):
        ride_metrics(gappy)


def test_rms_of_known_arrays():
    assert rms([3.0, -4.0]) == pytest.approx(np.sqrt(12.5), rel=1e-15)
    assert rms(np.full((5, 8), -2.0)) == pytest.approx(2.0, rel=1e-15)
