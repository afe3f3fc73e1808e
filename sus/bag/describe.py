"""The run description a bag carries (custom metadata): what made the recorded data.

Vehicle, damper and plant parameters, road profile with its parameters (and seed, for
random roads), control laws with theirs, the mode and the sus version, all read from the
same params files the nodes and offline tools use.
"""

from sus import __version__
from sus.config import SECTIONS, default_files, load_params, section


def describe(mode, road=None, road_params=None, controllers=(), measurement='truth',
             vehicle_files=None, road_files=None, controller_files=None, sensor_files=None,
             params=None, **extra):
    """Run description as a plain dict, ready for BagWriter(custom=...).

    Parameters
    ----------
    mode : str
        How the data was made, e.g. ``offline``, ``realtime``, ``lockstep``.
    road : str, optional
        Road profile name (config/roads.yaml).
    road_params : dict, optional
        Overrides of the profile's parameters.
    controllers : sequence of str
        Control laws used, in the order they ran.
    measurement : {'truth', 'sensors'}
        What the controllers read; with ``sensors`` the sensors' parameters are stored.
    vehicle_files, road_files, controller_files, sensor_files : list of paths, optional
        Params files instead of the defaults in config/.
    params : dict, optional
        Every parameter, as sus.config.load_params gives them ({dotted name: (value,
        source)}), instead of any params file: a study's case (sus.study.run.case_params).
    **extra
        Anything else known (scenario, duration_s, ...), stored as given.
    """
    def loaded(family, files):
        """The parameters of ``family`` (a config/*.yaml file's name)."""
        found = params if params is not None else load_params(files or default_files(family))
        return {name: entry for name, entry in found.items()
                if SECTIONS.get(name.partition('.')[0], (None,))[0] == family}

    description = {'sus_version': __version__, 'mode': mode, 'measurement': measurement,
                   'vehicle': _values(loaded('vehicle', vehicle_files))}
    if measurement == 'sensors':
        description['sensors'] = _values(loaded('sensors', sensor_files))
    if road is not None:
        road_values = _values(section(loaded('roads', road_files), road))
        road_values.update(road_params or {})
        description['road'] = {'profile': road, **road_values}
    if controllers:
        laws = loaded('controllers', controller_files)
        description['controllers'] = {law: _values(section(laws, law)) for law in controllers}
    description.update(extra)
    return description


def _values(params):
    """{dotted name: (value, file)} -> {dotted name: value}."""
    return {name: value for name, (value, _) in params.items()}
