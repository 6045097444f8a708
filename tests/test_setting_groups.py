"""One parameter idiom: every node declares its parameters from setting groups.

The cores' dataclasses carry each parameter's default, range (``setting``) or type
and choices (``option``), description and read-only flag; ``aifi_msgs_py.ros.params``
turns them into ROS parameters. These tests check the mechanism on its own and that
each node declares exactly its groups' fields with their descriptors.
"""

import dataclasses

import pytest

from aifi_msgs_py.settings import (SettingError, option, parameter_fields, ranged_fields,
                                   setting, validate)


@dataclasses.dataclass(frozen=True)
class Example:
    mode: str = option('learn', 'a mode', read_only=True, choices=('learn', 'deploy'))
    file: str = option('', 'a file')
    on: bool = option(False, 'a switch')
    names: tuple = option(('',), 'some names')
    poses: tuple = option((1.0, 2.0), 'some numbers')
    seed: int = option(0, 'any integer', read_only=True)
    rate: float = setting(50.0, 5.0, 500.0, 'a rate (Hz)')
    plain: tuple = (1, 2)   # not a parameter


def test_parameter_fields_are_the_setting_and_option_fields():
    fields = {f.name: f for f in parameter_fields(Example)}
    assert list(fields) == ['mode', 'file', 'on', 'names', 'poses', 'seed', 'rate']
    assert fields['mode'].choices == ('learn', 'deploy') and fields['mode'].read_only
    assert fields['rate'].range == (5.0, 500.0) and not fields['rate'].read_only
    assert [name for name, *_ in ranged_fields(Example)] == ['rate']


@pytest.mark.parametrize('change, field', [
    ({'mode': 'explore'}, 'mode'), ({'mode': 3}, 'mode'), ({'file': None}, 'file'),
    ({'on': 1}, 'on'), ({'names': ('a', 2)}, 'names'), ({'names': 'a'}, 'names'),
    ({'poses': (1.0, float('nan'))}, 'poses'), ({'seed': 1.5e400}, 'seed'),
    ({'rate': 501.0}, 'rate'),
])
def test_validate_refuses_a_bad_option_naming_the_field(change, field):
    with pytest.raises(SettingError, match=f'Example.{field} = ') as info:
        validate(dataclasses.replace(Example(), **change))
    assert info.value.field == field


def test_validate_takes_good_options():
    validate(Example(mode='deploy', file='x.json', on=True, names=('a', 'b'), poses=(0.0,),
                     seed=-3))


def test_an_option_default_must_say_its_type():
    with pytest.raises(TypeError):
        option([], 'a list default is shared between instances')
    with pytest.raises(TypeError):
        option((), 'an empty tuple has no element type')


# -- through ROS ---------------------------------------------------------------------------

def test_groups_with_an_empty_prefix_declare_top_level_parameters(ros_context):
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rcl_interfaces.msg import ParameterType

    from aifi_msgs_py.ros.params import serve_setting_groups
    changes = []
    node = Node('setting_groups_probe', context=ros_context)
    try:
        settings = serve_setting_groups(node, {'': Example}, changes.append)
        assert settings[''] == Example()
        assert node.has_parameter('mode') and node.has_parameter('rate')
        assert not node.has_parameter('plain')
        mode = node.describe_parameter('mode')
        assert mode.read_only and mode.type == ParameterType.PARAMETER_STRING
        assert 'deploy' in mode.additional_constraints
        assert node.describe_parameter('names').type == ParameterType.PARAMETER_STRING_ARRAY
        assert node.describe_parameter('poses').type == ParameterType.PARAMETER_DOUBLE_ARRAY
        rate = node.describe_parameter('rate')
        assert rate.floating_point_range[0].to_value == 500.0
        result = node.set_parameters([Parameter('mode', value='deploy')])[0]
        assert not result.successful and 'read-only' in result.reason
        result = node.set_parameters([Parameter('poses', value=[1.0, float('inf')])])[0]
        assert not result.successful and 'poses' in result.reason
        assert node.set_parameters([Parameter('names', value=['x', 'y'])])[0].successful
        assert changes[-1][''].names == ('x', 'y')   # arrays come back as tuples
    finally:
        node.destroy_node()


@pytest.mark.parametrize('override, message', [
    (('rate', 900.0), 'rate out of range: 900.0 is outside [5.0, 500.0]'),
    (('rate', 'fast'), "rate = 'fast' has the wrong type (want a floating-point number)"),
    (('rate', 300), 'rate = 300 has the wrong type (want a floating-point number: write 300.0, '
                    'not 300)'),
    (('mode', 'explore'), "mode = 'explore' is not one of learn, deploy"),
])
def test_a_node_given_a_bad_value_cannot_start_and_the_error_names_it(
        ros_context, override, message):
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from aifi_msgs_py.ros.params import ParameterValueError, serve_setting_groups
    name, value = override
    node = Node('setting_groups_probe', context=ros_context,
                parameter_overrides=[Parameter(name, value=value)])
    try:
        with pytest.raises(ParameterValueError) as info:
            serve_setting_groups(node, {'': Example}, lambda settings: None)
        assert str(info.value) == message and info.value.parameter == name
    finally:
        node.destroy_node()


def _node_groups():
    from aifi_behaviours.behaviour_node import BehaviourNode
    from aifi_behaviours.params import NODE_GROUPS as BEHAVIOUR_GROUPS
    from aifi_cognitive.params import PLANNER_NODE_GROUPS
    from aifi_cognitive.planner_node import PlannerNode
    from aifi_sim.params import SIM_NODE_GROUPS, TAIL_BEAT_GROUPS
    from aifi_sim.sim_node import SimNode
    from aifi_sim.tail_beat_node import TailBeatNode
    from aifi_swim_patterns.params import NODE_GROUPS as SWIM_GROUPS
    from aifi_swim_patterns.swim_pattern_node import SwimPatternNode
    return [(SimNode, SIM_NODE_GROUPS), (TailBeatNode, TAIL_BEAT_GROUPS),
            (SwimPatternNode, SWIM_GROUPS), (BehaviourNode, BEHAVIOUR_GROUPS),
            (PlannerNode, PLANNER_NODE_GROUPS)]


@pytest.mark.parametrize('index', range(5), ids=['sim_node', 'tail_beat', 'swim_pattern_node',
                                                 'behaviour_node', 'planner_node'])
def test_each_node_declares_exactly_its_groups_with_their_descriptors(ros_context, index):
    from aifi_msgs_py.ros.params import field_descriptor, full_name
    node_class, groups = _node_groups()[index]
    node = node_class(context=ros_context)
    try:
        expected = {}
        for group, cls in groups.items():
            for field in parameter_fields(cls):
                expected[full_name(group, field.name)] = field
        skipped = getattr(node_class, 'NOT_DECLARED', getattr(node_class, 'FOLLOWED', {}))
        declared = set(node._parameters) - {'use_sim_time', 'start_type_description_service'}
        assert declared == set(expected) - set(skipped)
        for name in declared:
            want, got = field_descriptor(expected[name]), node.describe_parameter(name)
            assert (got.description, got.read_only, got.type, list(got.floating_point_range),
                    list(got.integer_range)) == \
                (want.description, want.read_only, want.type, list(want.floating_point_range),
                 list(want.integer_range)), name
    finally:
        node.destroy_node()


def test_the_params_modules_and_the_lockstep_gate_are_core_without_rclpy():
    import subprocess
    import sys
    modules = ('aifi_msgs_py.settings', 'aifi_msgs_py.coordination', 'aifi_sim.params',
               'aifi_sim.lockstep_gate', 'aifi_cognitive.params', 'aifi_behaviours.params',
               'aifi_swim_patterns.params')
    code = f'import sys; import {", ".join(modules)}; sys.exit("rclpy" in sys.modules)'
    assert subprocess.run([sys.executable, '-c', code]).returncode == 0
