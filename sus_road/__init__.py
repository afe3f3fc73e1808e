"""Road profiles: the height of the road under each of the 8 wheels as a function of time."""

from sus_plant.params import ParameterError
from sus_plant.schema import schema
from sus_road.bump import HalfSineBump, HalfSineBumpParameters
from sus_road.csv_road import CsvRoad, CsvRoadParameters
from sus_road.iso8608 import Iso8608Parameters, Iso8608Road
from sus_road.sine import PitchModeParameters, RollModeParameters, SineParameters, SineRoad
from sus_road.step import AxleStep, AxleStepParameters

#: Road profiles by name; each entry builds the road from (axle_positions_m, **params).
ROADS = {
    'pitch_mode': SineRoad.pitch_mode,
    'roll_mode': SineRoad.roll_mode,
    'sine': SineRoad.from_params,
    'step': AxleStep.from_params,
    'iso8608': Iso8608Road.from_params,
    'bump': HalfSineBump.from_params,
    'csv': CsvRoad.from_params,
    'flat': SineRoad.flat,
}
#: The schema {key: Parameter} of each profile's parameters (config/roads.yaml).
ROAD_SCHEMAS = {
    'pitch_mode': schema(PitchModeParameters),
    'roll_mode': schema(RollModeParameters),
    'sine': schema(SineParameters),
    'step': schema(AxleStepParameters),
    'iso8608': schema(Iso8608Parameters),
    'bump': schema(HalfSineBumpParameters),
    'csv': schema(CsvRoadParameters),
    'flat': {},
}


def make_road(name, axle_positions_m, **params):
    """Build the road profile registered as ``name`` (see config/roads.yaml)."""
    if name not in ROADS:
        raise ParameterError(f'road profile must be one of {sorted(ROADS)}, got {name!r}')
    try:
        return ROADS[name](axle_positions_m, **params)
    except TypeError as error:
        raise ParameterError(f'bad parameters for road {name!r}: {error}') from error


__all__ = ['ROADS', 'ROAD_SCHEMAS', 'AxleStep', 'CsvRoad', 'HalfSineBump', 'Iso8608Road',
           'SineRoad', 'make_road']
