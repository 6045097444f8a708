"""ROS parameters from ranged settings (nodes only; imports rclpy types).

:func:`declare_settings` declares one parameter per
:func:`aifi_msgs_py.settings.setting` field of a dataclass, named
``<prefix>.<field>``, with the field's description and range in its
``ParameterDescriptor`` — what ``ros2 param describe`` shows. rclpy then
refuses out-of-range values and wrong types by itself; :func:`refuse_non_finite`
is the part of an on-set-parameters callback that refuses NaN and infinity,
which rclpy's range check lets through.
"""

import math

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)

from aifi_msgs_py.settings import ranged_fields


def float_range(lo, hi):
    return [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]


def ranged_descriptor(default, lo, hi, description):
    """A descriptor with an integer or floating-point range matching ``default``'s type."""
    if isinstance(default, int) and not isinstance(default, bool):
        return ParameterDescriptor(description=description, integer_range=[
            IntegerRange(from_value=int(lo), to_value=int(hi), step=1)])
    return ParameterDescriptor(description=description, floating_point_range=float_range(lo, hi))


def declare_settings(node, prefix, config_cls, defaults=None):
    """Declare ``prefix.<field>`` for every ranged field of ``config_cls``; return the names."""
    names = []
    for name, default, (lo, hi), description in ranged_fields(config_cls):
        value = (defaults or {}).get(name, default)
        if not (isinstance(default, int) and not isinstance(default, bool)):
            value = float(value)
        node.declare_parameter(f'{prefix}.{name}', value,
                               ranged_descriptor(default, lo, hi, description))
        names.append(f'{prefix}.{name}')
    return names


def settings_from_parameters(node, prefix, config_cls, overrides=None):
    """Build ``config_cls`` from the node's ``prefix.*`` parameters (``overrides`` win)."""
    values = {}
    for name, *_ in ranged_fields(config_cls):
        full = f'{prefix}.{name}'
        values[name] = overrides[full] if overrides and full in overrides else \
            node.get_parameter(full).value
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

    Every Aifi node runs on the simulator's time (DESIGN.md section 4), so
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
    """{group: validated dataclass} from the node's parameters, for ``groups`` {prefix: cls}."""
    from aifi_msgs_py.settings import validate
    return {group: validate(settings_from_parameters(node, group, cls, overrides))
            for group, cls in groups.items()}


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


def serve_setting_groups(node, groups, on_change, defaults=None):
    """Declare every group of ``groups`` {prefix: cls} on ``node`` and keep it served.

    Sets are checked with :func:`check_setting_groups` (refused with the reason,
    nothing changed); after an accepted set that touches a group,
    ``on_change(settings)`` gets the new {prefix: dataclass}. ``defaults``
    {'prefix.name': value} overrides the dataclass defaults (a shipped params
    file). Returns the settings in force now.
    """
    defaults = defaults or {}
    for group, cls in groups.items():
        prefix = group + '.'
        declare_settings(node, group, cls, {k[len(prefix):]: v for k, v in defaults.items()
                                            if k.startswith(prefix)})
    node.add_on_set_parameters_callback(lambda params: check_setting_groups(node, groups, params))

    def apply(params):
        if any(p.name.split('.', 1)[0] in groups for p in params):
            on_change(read_setting_groups(node, groups))
    node.add_post_set_parameters_callback(apply)
    return read_setting_groups(node, groups)
