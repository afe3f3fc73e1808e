"""The control laws, registered by name."""

from sus_controller.laws.add import Add, SkyhookAdd
from sus_controller.laws.groundhook import Groundhook
from sus_controller.laws.hybrid import Hybrid
from sus_controller.laws.lqr import ClippedLqr
from sus_controller.laws.passive import Passive
from sus_controller.laws.skyhook import ContinuousSkyhook, OnOffSkyhook
from sus_plant.params import ParameterError

LAWS = {law.name: law for law in (Passive, OnOffSkyhook, ContinuousSkyhook, Groundhook, Hybrid,
                                  Add, SkyhookAdd, ClippedLqr)}


def make_law(name, damper, vehicle=None, **params):
    """Build the law registered as ``name`` with its parameters (see config/controllers.yaml).

    ``vehicle`` (sus_plant.VehicleParams) is needed by the laws designed on the vehicle
    model (``needs_vehicle``) and ignored by the others.
    """
    if name not in LAWS:
        raise ParameterError(f'law must be one of {sorted(LAWS)}, got {name!r}')
    law = LAWS[name]
    if not law.needs_vehicle:
        return law(damper, **params)
    if vehicle is None:
        raise ParameterError(f'{name} is designed on the vehicle model: it needs the vehicle '
                             'parameters')
    return law(damper, vehicle, **params)


__all__ = ['LAWS', 'Add', 'ClippedLqr', 'ContinuousSkyhook', 'Groundhook', 'Hybrid',
           'OnOffSkyhook', 'Passive', 'SkyhookAdd', 'make_law']
