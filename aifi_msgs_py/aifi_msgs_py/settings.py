"""Ranged settings: dataclass fields that carry their range and description.

The project's tunables (the simulator's physics and sensors, the swim
patterns' kinematic parameters) are dataclass fields made with
:func:`setting`; their range is the chapter's "scope of learning
parameters" (prior knowledge, mechanical limits). Nodes declare one ROS
parameter per field from this metadata, the learners read their bounds from
it, and :func:`validate` refuses anything outside — so each range is written
once.
"""

import dataclasses
import math


def setting(default, lo, hi, description):
    """A dataclass field with its closed range ``[lo, hi]`` and description in ``metadata``."""
    return dataclasses.field(
        default=default, metadata={'range': (lo, hi), 'description': description})


def ranged_fields(config_cls):
    """The fields of ``config_cls`` that carry a range: (name, default, (lo, hi), description)."""
    for f in dataclasses.fields(config_cls):
        if 'range' in f.metadata:
            yield f.name, f.default, f.metadata['range'], f.metadata['description']


def check_value(owner, name, value, bounds=None):
    """``ValueError`` naming ``owner.name`` unless ``value`` is a finite number inside ``bounds``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f'{owner}.{name} = {value!r} is not a finite number')
    if bounds is not None:
        lo, hi = bounds
        if not lo <= value <= hi:
            raise ValueError(f'{owner}.{name} = {value!r} is outside [{lo}, {hi}]')


def validate(config):
    """Raise ``ValueError`` naming the first field that is out of its range or not finite."""
    owner = type(config).__name__
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        for v in (value if isinstance(value, tuple) else (value,)):
            check_value(owner, f.name, v)
        if 'range' in f.metadata:
            check_value(owner, f.name, value, f.metadata['range'])
    return config
