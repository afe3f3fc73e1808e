"""Ride-quality metrics of simulated runs: plain numpy/scipy, no ROS."""

from sus.metrics.absorbed_power import (
    absorbed_power,
    ap_response,
    ap_sos,
    instantaneous_absorbed_power,
)
from sus.metrics.iso2631 import crest_factor, rms, vdv, weighted, weighted_rms, wk_response, wk_sos
from sus.metrics.ride import even_step, ride_metrics, vehicle_ride_metrics
from sus.metrics.suspension import coil_power, travel_limit_fraction, tyre_lift_fraction

__all__ = ['absorbed_power', 'ap_response', 'ap_sos', 'coil_power', 'crest_factor', 'even_step',
           'instantaneous_absorbed_power', 'ride_metrics', 'rms', 'travel_limit_fraction',
           'tyre_lift_fraction', 'vdv', 'vehicle_ride_metrics', 'weighted', 'weighted_rms',
           'wk_response', 'wk_sos']
