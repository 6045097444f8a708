"""ROS parameters from settings dataclasses (nodes only; imports rclpy types).

:func:`declare_settings` declares one parameter per
:func:`aifi_msgs_py.settings.setting` or :func:`~aifi_msgs_py.settings.option`
field of a dataclass, named ``<prefix>.<field>`` (or ``<field>`` for the prefix
``''``, a node's own top-level parameters), with the field's description, range
and read-only flag in its ``ParameterDescriptor`` — what ``ros2 param describe``
shows. rclpy then refuses out-of-range values, wrong types and sets of read-only
parameters by itself; :func:`refuse_non_finite` is the part of an
on-set-parameters callback that refuses NaN and infinity, which rclpy's range
check lets through. :func:`serve_setting_groups` does all of it for a node's
groups ``{prefix: dataclass}``, and :func:`describe_groups` prints them without
ROS (an executable's ``--help``).
"""

import math

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)

from aifi_msgs_py.settings import SettingError, parameter_fields, validate


class ParameterValueError(ValueError):
    """A parameter a node cannot start with; ``parameter`` is its full ROS name."""

    def __init__(self, message, parameter):
        super().__init__(message)
        self.parameter = parameter


def float_range(lo, hi):
    return [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]


def _is_int(value):
    return isinstance(value, int) and not isinstance(value, bool)


_SCALAR_TYPES = ((bool, ParameterType.PARAMETER_BOOL, ParameterType.PARAMETER_BOOL_ARRAY),
                 (int, ParameterType.PARAMETER_INTEGER, ParameterType.PARAMETER_INTEGER_ARRAY),
                 (float, ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_DOUBLE_ARRAY),
                 (str, ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_STRING_ARRAY))


def parameter_type(default, element=None):
    """The ROS parameter type of a field with this default (a tuple: an array of
    ``element``, or of its first element's type)."""
    if isinstance(default, tuple):
        kind = type(default[0]) if default else element
    else:
        kind = type(default)
    for python, scalar, array in _SCALAR_TYPES:
        if kind is python:
            return array if isinstance(default, tuple) else scalar
    raise TypeError(f'no ROS parameter type for a default of {default!r}')


def ranged_descriptor(default, lo, hi, description, read_only=False):
    """A descriptor with an integer or floating-point range matching ``default``'s type."""
    if _is_int(default):
        return ParameterDescriptor(description=description, read_only=read_only, integer_range=[
            IntegerRange(from_value=int(lo), to_value=int(hi), step=1)])
    return ParameterDescriptor(description=description, read_only=read_only,
                               floating_point_range=float_range(lo, hi))


def field_descriptor(field):
    """The ``ParameterDescriptor`` of a :class:`~aifi_msgs_py.settings.Field`."""
    if field.range is not None:
        descriptor = ranged_descriptor(field.default, *field.range, field.description,
                                       field.read_only)
    else:
        descriptor = ParameterDescriptor(description=field.description,
                                         read_only=field.read_only)
    descriptor.type = parameter_type(field.default, field.element)
    if field.choices:
        descriptor.additional_constraints = 'one of: ' + ', '.join(field.choices)
    return descriptor


def full_name(prefix, name):
    return f'{prefix}.{name}' if prefix else name


def _from_ros(field, value):
    """A parameter's value as the dataclass holds it (arrays as tuples, floats as floats)."""
    if isinstance(field.default, tuple):
        return () if value is None else tuple(value)   # None: an unset array
    if type(field.default) is float and _is_int(value):
        return float(value)
    return value


def _declare(node, name, value, field):
    from rclpy.exceptions import ParameterException
    descriptor = field_descriptor(field)
    if isinstance(value, list) and not value:   # an empty array: declared unset, typed
        from rclpy.parameter import Parameter
        value = Parameter.Type(descriptor.type)
    try:
        node.declare_parameter(name, value, descriptor)
    except ParameterException as exc:
        given = getattr(node, '_parameter_overrides', {}).get(name)
        given = given.value if given is not None else value
        if isinstance(given, (list, tuple)) or type(given).__name__ == 'array':
            given = list(given)
        reason = str(exc).rsplit(': ', 1)[0]   # rclpy appends ': <name>'
        if 'expecting type' in reason:
            message = (f'{name} = {given!r} has the wrong type '
                       f'(want {_type_word(field.default, field.element)}'
                       f'{_written_as_float(field.default, given)})')
        elif field.range is not None:
            message = f'{name} out of range: {given!r} is outside [{field.range[0]}, ' \
                      f'{field.range[1]}]'
        else:
            message = f'{name} = {given!r} {reason}'
        raise ParameterValueError(message, name) from None


def _type_word(default, element=None):
    words = {bool: 'a bool', int: 'an integer', float: 'a floating-point number',
             str: 'a string'}
    if isinstance(default, tuple):
        kind = type(default[0]) if default else element
        return 'a list of ' + words[kind].split(' ', 1)[1] + 's'
    return words[type(default)]


def _written_as_float(default, given):
    """': write 1.0, not 1' when a whole number was given for a floating-point parameter
    (ROS parameters are typed: ``-p x:=1`` is an integer, which a double refuses)."""
    if type(default) is float and _is_int(given):
        return f': write {float(given)!r}, not {given!r}'
    return ''


def declare_settings(node, prefix, config_cls, defaults=None, skip=()):
    """Declare a parameter for every setting/option field of ``config_cls`` (``prefix.<field>``,
    or ``<field>`` for the prefix ``''``) but those named in ``skip``; return the names.

    ``defaults`` {field: value} overrides the dataclass defaults. A value given to the
    node (``-p``, ``--params-file``) that rclpy refuses raises
    :class:`ParameterValueError` naming the parameter."""
    names = []
    for field in parameter_fields(config_cls):
        name = full_name(prefix, field.name)
        if name in skip:
            continue
        value = (defaults or {}).get(field.name, field.default)
        if isinstance(value, tuple):
            value = list(value)
        elif type(field.default) is float:
            value = float(value)
        _declare(node, name, value, field)
        names.append(name)
    return names


def _value_or_unset(node, name):
    """The parameter's value; None for an array declared unset (:func:`_declare`)."""
    from rclpy.exceptions import ParameterUninitializedException
    try:
        return node.get_parameter(name).value
    except ParameterUninitializedException:
        return None


def settings_from_parameters(node, prefix, config_cls, overrides=None):
    """Build ``config_cls`` from the node's ``prefix.*`` parameters (``overrides`` win); a field
    the node does not declare (one it derives from elsewhere) keeps its dataclass default."""
    values = {}
    for field in parameter_fields(config_cls):
        full = full_name(prefix, field.name)
        if overrides and full in overrides:
            values[field.name] = _from_ros(field, overrides[full])
        elif node.has_parameter(full):
            values[field.name] = _from_ros(field, _value_or_unset(node, full))
    return config_cls(**values)


def refuse_non_finite(params):
    """A failed ``SetParametersResult`` naming the first NaN/inf value, or None."""
    for p in params:
        values = p.value if isinstance(p.value, (list, tuple)) else [p.value]
        for v in values:
            if isinstance(v, float) and not math.isfinite(v):
                return SetParametersResult(successful=False,
                                           reason=f'{p.name} must be finite, got {p.value}')
    return None


def refuse_undeclared(node, params):
    """A failed ``SetParametersResult`` naming a parameter ``node`` never declared, or None.

    rclpy 7.1.6 lets a parameter named ``''`` past its undeclared-name check
    (``any()`` over the names is false for ``''``), so without this every node
    took ``''`` as a new parameter. Register the callback after declaring.
    """
    for p in params:
        if not node.has_parameter(p.name):
            return SetParametersResult(
                successful=False, reason=f'{p.name!r} is not a parameter of {node.get_name()}')
    return None


def default_to_sim_time(node):
    """Run ``node`` on ``/clock`` unless the user set ``use_sim_time`` themselves.

    Every Aifi node runs on the simulator's time (docs/design.md: time), so
    ``ros2 run`` needs no ``-p use_sim_time:=true``; a user's own value (from
    the command line, a params file, or the constructor) wins. rclpy keeps
    the overrides it was given in ``Node._parameter_overrides``.
    """
    from rclpy.parameter import Parameter
    if 'use_sim_time' not in getattr(node, '_parameter_overrides', {}):
        node.set_parameters([Parameter('use_sim_time', value=True)])


def load_params_file(path, node_name):
    """The ``ros__parameters`` of ``node_name`` (or ``/**``) in a --params-file YAML, flattened.

    Returns ``{'group.name': value}``. Raises ``ValueError`` naming the file
    when it is unreadable or not in the --params-file format.
    """
    import yaml
    try:
        with open(path) as handle:
            data = yaml.safe_load(handle)
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f'parameters file {path}: {exc}') from None
    if not isinstance(data, dict):
        raise ValueError(f'parameters file {path}: not a --params-file mapping')
    flat = {}
    for key in ('/**', node_name, '/' + node_name.lstrip('/')):
        section = data.get(key)
        if isinstance(section, dict) and isinstance(section.get('ros__parameters'), dict):
            _flatten(section['ros__parameters'], '', flat)
    if not flat:
        raise ValueError(f'parameters file {path}: no ros__parameters for /** or {node_name}')
    return flat


def _flatten(tree, prefix, out):
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            _flatten(value, name + '.', out)
        else:
            out[name] = value


def read_setting_groups(node, groups, overrides=None):
    """{group: validated dataclass} from the node's parameters, for ``groups`` {prefix: cls}.

    A refusal raises :class:`ParameterValueError` (a ``ValueError``) with
    :func:`~aifi_msgs_py.settings.validate`'s message, naming the ROS parameter."""
    settings = {}
    for group, cls in groups.items():
        try:
            settings[group] = validate(settings_from_parameters(node, group, cls, overrides))
        except SettingError as exc:
            name = full_name(group, exc.field)
            message = str(exc).replace(f'{cls.__name__}.{exc.field} ', f'{name} ', 1)
            raise ParameterValueError(message, name) from None
    return settings


def check_setting_groups(node, groups, params):
    """An on-set-parameters verdict: refuse non-finite values and anything that would not
    make valid settings; accept the rest (rclpy has checked ranges and types)."""
    refusal = refuse_undeclared(node, params) or refuse_non_finite(params)
    if refusal is not None:
        return refusal
    try:
        read_setting_groups(node, groups, {p.name: p.value for p in params})
    except (ValueError, TypeError) as exc:
        return SetParametersResult(successful=False, reason=str(exc))
    return SetParametersResult(successful=True)


def serve_setting_groups(node, groups, on_change, defaults=None, skip=()):
    """Declare every group of ``groups`` {prefix: cls} on ``node`` and keep it served.

    Sets are checked with :func:`check_setting_groups` (refused with the reason,
    nothing changed); after an accepted set that touches a group,
    ``on_change(settings)`` gets the new {prefix: dataclass}. ``defaults``
    {'prefix.name': value} overrides the dataclass defaults (a shipped params
    file); ``skip`` names fields not to declare (they keep their dataclass
    default in the settings: the node derives them from elsewhere). Returns the
    settings in force now; raises :class:`ParameterValueError` if the node was
    given a value it cannot start with.
    """
    defaults = defaults or {}
    declared = set()
    for group, cls in groups.items():
        prefix = group + '.' if group else ''
        own = {k[len(prefix):]: v for k, v in defaults.items()
               if k.startswith(prefix) and (group or '.' not in k)}
        declared.update(declare_settings(node, group, cls, own, skip))
    settings = read_setting_groups(node, groups)
    node.add_on_set_parameters_callback(lambda params: check_setting_groups(node, groups, params))

    def apply(params):
        if any(p.name in declared for p in params):
            on_change(read_setting_groups(node, groups))
    node.add_post_set_parameters_callback(apply)
    return settings


def describe_groups(groups, defaults=None, skip=()):
    """The help text of a node's parameters: one entry per declared field of ``groups``
    {prefix: cls}, with its type, default, range, choices, read-only flag and description."""
    import textwrap
    lines = []
    for group, cls in groups.items():
        for field in parameter_fields(cls):
            name = full_name(group, field.name)
            if name in skip:
                continue
            default = (defaults or {}).get(name, field.default)
            facts = [_type_word(field.default, field.element), f'default {_shown(default)}']
            if field.range is not None:
                facts.append(f'range [{_shown(field.range[0])}, {_shown(field.range[1])}]')
            if field.choices:
                facts.append('one of ' + '|'.join(field.choices))
            if field.read_only:
                facts.append('read-only')
            lines.append(f'  {name} ({", ".join(facts)})')
            lines += textwrap.wrap(' '.join(field.description.split()), 76,
                                   initial_indent='      ', subsequent_indent='      ',
                                   break_on_hyphens=False)
    return '\n'.join(lines)


def _shown(value):
    if isinstance(value, tuple):
        value = list(value)
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, float):
        text = f'{value:.6g}'
        return text if any(c in text for c in '.en') else text + '.0'
    return str(value)
