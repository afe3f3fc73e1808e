"""The schema of a parameter: its type, unit, range and description, written once.

Each configurable thing declares its parameters as dataclass fields made by ``parameter``
(VehicleParams, the dampers, the laws' parameters, the road profiles', the nodes' own in
sus.node_parameters); ``schema(cls)`` reads them back. Their defaults are in config/*.yaml
only; the ROS nodes build their parameter descriptors from the schema and the offline tools
(sus.config) check values against the same ranges.
"""

from dataclasses import dataclass, field, fields

__all__ = ['Parameter', 'parameter', 'schema']

_KEY = 'parameter'


@dataclass(frozen=True)
class Parameter:
    """One parameter.

    type : float, int, bool, str, or tuple (of floats)
    unit : SI unit as written in the docs ('N s/m', 'm/s^2', '-' for a pure number); None
        for a string or a flag
    range : (low, high), bounds included, of the value or of each element of a tuple;
        None for a string or a flag. The core refuses some bounds themselves (a mass of 0).
    description : what it means, without the unit
    choices : the values a string may take; empty for any
    read_only : False for the parameters a running node lets be changed
    unset : True if it has no default (config/*.yaml gives none): a node declares it
        without a value and the user gives it where it is needed (csv.path)
    """

    type: type
    unit: str | None
    range: tuple | None
    description: str
    choices: tuple = ()
    read_only: bool = True
    unset: bool = False

    @property
    def text(self):
        """The description with the unit and the choices, as ``ros2 param describe`` shows it."""
        text = self.description
        if self.choices:
            text += f' (one of {", ".join(self.choices)})'
        return f'{text} [{self.unit}]' if self.unit else text

    def problem(self, value):
        """Why ``value`` is out of this parameter's range or choices, or None if it is not.

        The type is the core's to check (with its own words): a value of another type is
        passed here.
        """
        if self.choices:
            if value not in self.choices:
                return f'must be one of {", ".join(self.choices)}, got {value!r}'
            return None
        if self.range is None:
            return None
        low, high = self.range
        values = value if isinstance(value, (list, tuple)) else [value]
        for item in values:
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                return None
            if not low <= item <= high:
                return f'must be in [{low:g}, {high:g}], got {value!r}'
        return None


def parameter(unit, range, description, *, choices=(), changeable=False, unset=False):
    """A dataclass field with no default whose metadata is its Parameter (type: the
    field's annotation). ``changeable``: a running node lets it be changed."""
    return field(metadata={_KEY: dict(unit=unit, range=range, description=description,
                                      choices=tuple(choices), read_only=not changeable,
                                      unset=unset)})


def schema(cls):
    """{name: Parameter} of the fields of dataclass ``cls`` made by ``parameter``, in order."""
    return {f.name: Parameter(f.type, **f.metadata[_KEY]) for f in fields(cls)
            if _KEY in f.metadata}
