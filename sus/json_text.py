"""JSON as the tools print it for other programs: strict, so that any parser reads it.

Python's json writes a float that is not a number as ``NaN`` or ``Infinity``, which JSON
has not (jq and strict parsers refuse the whole text). A figure that is not a number (the
crest factor of a road with no motion, a ratio to a passive run of zero) is ``null`` here.
"""

import json
import math


def dumps(value, **options):
    """``json.dumps`` of ``value`` with every float that is not finite written as null."""
    return json.dumps(_finite(value), allow_nan=False, **options)


def _finite(value):
    if isinstance(value, float):   # numpy's float64 too
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: _finite(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(item) for item in value]
    return value
