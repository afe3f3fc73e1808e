"""The 11-DOF model of the 8x8 vehicle, its MR dampers and its fixed-step integration.

Only the corner names load with the package: the parameters need numpy, and the compiled
parts (damper, model, plant) numba, half a second of start-up. They are imported on first
use, so that what needs only the corner names (the topic contract, the tools that talk to
a running node set) starts without either.
"""

import importlib

from sus_plant.corners import CORNERS, N_CORNERS

_ON_FIRST_USE = {'ParameterError': 'params', 'VehicleParams': 'params',
                 'BinghamDamper': 'damper', 'BoucWenDamper': 'damper', 'make_damper': 'damper',
                 'Outputs': 'model', 'VehicleModel': 'model', 'Plant': 'plant'}

__all__ = ['BinghamDamper', 'BoucWenDamper', 'CORNERS', 'N_CORNERS', 'Outputs', 'ParameterError',
           'Plant', 'VehicleModel', 'VehicleParams', 'make_damper']


def __getattr__(name):
    module = _ON_FIRST_USE.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    return getattr(importlib.import_module(f'sus_plant.{module}'), name)
