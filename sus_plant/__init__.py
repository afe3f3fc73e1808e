"""The 11-DOF model of the 8x8 vehicle, its MR dampers and its fixed-step integration.

The compiled parts (damper, model, plant) load numba, half a second of start-up: they are
imported on first use, so that what needs only the corner names (the topic contract, the
tools that talk to a running node set) starts without it.
"""

import importlib

from sus_plant.params import CORNERS, N_CORNERS, ParameterError, VehicleParams

_COMPILED = {'BinghamDamper': 'damper', 'BoucWenDamper': 'damper', 'make_damper': 'damper',
             'Outputs': 'model', 'VehicleModel': 'model', 'Plant': 'plant'}

__all__ = ['BinghamDamper', 'BoucWenDamper', 'CORNERS', 'N_CORNERS', 'Outputs', 'ParameterError',
           'Plant', 'VehicleModel', 'VehicleParams', 'make_damper']


def __getattr__(name):
    module = _COMPILED.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    return getattr(importlib.import_module(f'sus_plant.{module}'), name)
