"""Ride metrics of one run: body motion, tyre load, suspension travel, ISO 2631-1 values,
absorbed power and MR coil power."""

import numpy as np

from sus.metrics.absorbed_power import instantaneous_absorbed_power
from sus.metrics.iso2631 import crest_factor, rms, vdv, weighted
from sus.metrics.suspension import coil_power, travel_limit_fraction, tyre_lift_fraction
from sus_plant.model import HEAVE

__all__ = ['even_step', 'first_kept', 'ride_metrics', 'vehicle_ride_metrics']

#: Relative tolerance on a constant time step: stamps in integer nanoseconds at 1 kHz.
_STEP_RTOL = 1e-6


def ride_metrics(run, start_s=0.0, travel_limit_m=None, coil_resistance_ohm=None):
    """Scalar ride metrics of ``run`` over the samples at time >= ``start_s``.

    The Wk and absorbed-power filters run over the whole record, so their start-up
    transients fall before ``start_s`` when that is late enough (a few seconds settle the
    0.4 Hz high-pass of Wk). The absorbed power is that of the vertical acceleration at the
    CG, standing in for the crew seat.

    Parameters
    ----------
    run : sus.simulation.Run
        Time histories at a constant step; ``time_s`` holds at least two samples.
    start_s : float
        First time [s] included, e.g. to skip a start-up transient.
    travel_limit_m : float, optional
        Suspension travel from static equilibrium to the stops [m]
        (``VehicleParams.suspension_travel_limit_m``); adds ``travel_limit_fraction``.
    coil_resistance_ohm : float, optional
        Resistance of one MR damper coil [ohm]; adds ``coil_power_W``, computed over the
        samples whose eight currents are known (a recording's last state has no command).

    Returns
    -------
    dict of str to float
        Keyed by name with units::

            cg_acceleration_rms_m_per_s2         rms heave acceleration at the CG
            pitch_acceleration_rms_rad_per_s2    rms pitch acceleration
            roll_acceleration_rms_rad_per_s2     rms roll acceleration
            pitch_rms_rad, roll_rms_rad          rms pitch and roll angle
            pitch_rate_rms_rad_per_s             rms pitch rate
            roll_rate_rms_rad_per_s              rms roll rate
            peak_body_displacement_m             max |z| of the CG
            peak_cg_acceleration_m_per_s2        max |z''| of the CG (NRMM's 2.5 g)
            peak_pitch_rad, peak_roll_rad        max |theta|, max |phi|
            ntf_min, ntf_max, ntf_range          normalised tyre force over all wheels [-]
            suspension_travel_max_m              max |deflection| over all corners
            suspension_travel_rms_m              rms deflection over all corners
            wk_rms_m_per_s2                      a_w, ISO 2631-1 Wk-weighted rms at the CG
            vdv_m_per_s1_75                      vibration dose value of a_w
            crest_factor                         peak |a_w| / a_w [-]
            absorbed_power_W                     mean absorbed power at the CG (6 W limit)
            tyre_lift_fraction                   share of wheel-time with NTF < 0.1 [-]
            travel_limit_fraction                max |deflection| / travel_limit_m [-]
            coil_power_W                         mean I^2 R of the eight coils together

        The last two only when ``travel_limit_m`` and ``coil_resistance_ohm`` are given.
    """
    time_s = np.asarray(run.time_s, dtype=float)
    if time_s.ndim != 1 or time_s.size < 2:
        raise ValueError(f'run.time_s must be 1-D with at least 2 samples, '
                         f'got shape {time_s.shape}')
    fs_hz = 1.0 / even_step(time_s)
    # The samples from start_s on, as a slice (the times increase): each series kept is a
    # contiguous copy of its part, as a boolean mask made it, at a fraction of the cost.
    keep = slice(first_kept(time_s, start_s), None)

    def kept(series):
        return np.ascontiguousarray(np.asarray(series, dtype=float)[keep])

    heave, pitch, roll = kept(run['body_position']).T
    _, pitch_rate, roll_rate = kept(run['body_velocity']).T
    acceleration = np.asarray(run['body_acceleration'], dtype=float)
    cg, pitch_acceleration, roll_acceleration = kept(acceleration).T
    ntf = kept(run['normalised_tyre_force'])
    deflection = kept(run['deflection'])
    a_w = weighted(acceleration[:, HEAVE], fs_hz)[keep]
    power = instantaneous_absorbed_power(acceleration[:, HEAVE], fs_hz)[keep]
    metrics = {
        'cg_acceleration_rms_m_per_s2': rms(cg),
        'pitch_acceleration_rms_rad_per_s2': rms(pitch_acceleration),
        'roll_acceleration_rms_rad_per_s2': rms(roll_acceleration),
        'pitch_rms_rad': rms(pitch),
        'roll_rms_rad': rms(roll),
        'pitch_rate_rms_rad_per_s': rms(pitch_rate),
        'roll_rate_rms_rad_per_s': rms(roll_rate),
        'peak_body_displacement_m': _peak(heave),
        'peak_cg_acceleration_m_per_s2': _peak(cg),
        'peak_pitch_rad': _peak(pitch),
        'peak_roll_rad': _peak(roll),
        'ntf_min': float(ntf.min()),
        'ntf_max': float(ntf.max()),
        'ntf_range': float(ntf.max() - ntf.min()),
        'suspension_travel_max_m': _peak(deflection),
        'suspension_travel_rms_m': rms(deflection),
        'wk_rms_m_per_s2': rms(a_w),
        'vdv_m_per_s1_75': vdv(a_w, fs_hz),
        'crest_factor': crest_factor(a_w),
        'absorbed_power_W': float(np.mean(power)),
        'tyre_lift_fraction': tyre_lift_fraction(ntf),
    }
    if travel_limit_m is not None:
        metrics['travel_limit_fraction'] = travel_limit_fraction(deflection, travel_limit_m)
    if coil_resistance_ohm is not None:
        current = kept(run.current_A)
        known = np.isfinite(current).all(axis=1)
        if not known.any():
            raise ValueError('run.current_A holds no sample with all currents known '
                             f'after start_s = {start_s!r}')
        metrics['coil_power_W'] = coil_power(current[known], coil_resistance_ohm)
    return metrics


def vehicle_ride_metrics(run, model, start_s=0.0):
    """``ride_metrics`` of ``run`` with the travel limit and coil resistance of ``model``
    (sus_plant.VehicleModel)."""
    return ride_metrics(run, start_s, travel_limit_m=model.vehicle.suspension_travel_limit_m,
                        coil_resistance_ohm=model.damper.coil_resistance_ohm)


def _peak(x):
    return float(np.max(np.abs(x)))


def first_kept(time_s, start_s):
    """The index of the first of the increasing sample times ``time_s`` [s] at or after
    ``start_s`` [s]; ValueError if none is."""
    index = int(np.searchsorted(time_s, start_s))
    if index == len(time_s):
        raise ValueError(f'start_s must not be later than the last sample at {time_s[-1]:g} s, '
                         f'got {start_s!r}')
    return index


def even_step(time_s):
    """The constant step [s] of ``time_s``; ValueError naming the gaps if it has any.

    The Wk and absorbed-power filters are defined at one sampling rate: a record that lost
    samples (a recorder short of CPU) would be filtered at a wrong rate across each gap.
    """
    steps = np.diff(time_s)
    step = float(np.median(steps))
    uneven = np.flatnonzero(np.abs(steps - step) > _STEP_RTOL * step)
    if step <= 0.0 or uneven.size:
        worst = uneven[np.argmax(np.abs(steps[uneven] - step))] if uneven.size else 0
        raise ValueError(f'run.time_s must be evenly spaced: {uneven.size} of {steps.size} '
                         f'steps differ from the median {step * 1e3:g} ms, the worst '
                         f'{steps[worst] * 1e3:g} ms after {time_s[worst]:.6g} s')
    return step
