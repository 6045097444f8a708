"""The fish cannot localise itself: no controller reads ``ground_truth/odom``.

Controllers are the swim-pattern, behaviour and cognitive packages. Two
checks: (1) statically, no module of theirs names the topic, its constant
or the camera's readings type; (2) at run time, no node they define
subscribes to it. The checker is itself tested on a planted violation, so
this test fails if the rule is broken.
"""

import ast
import importlib
import inspect
import pkgutil

import pytest

from aifi_msgs_py import topics

CONTROLLER_PACKAGES = ('aifi_swim_patterns', 'aifi_behaviours', 'aifi_cognitive')
FORBIDDEN_NAMES = {'GROUND_TRUTH_ODOM', 'GroundTruth', 'ground_truth_from_odom',
                   'GROUND_TRUTH_BUMPS', 'bump_from_marker'}


def violations(source, filename='<source>'):
    """Places in ``source`` that read the overhead camera."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and \
                'ground_truth' in node.value:
            found.append((filename, node.lineno, node.value))
        elif isinstance(node, ast.Name) and node.id in FORBIDDEN_NAMES:
            found.append((filename, node.lineno, node.id))
        elif isinstance(node, ast.Attribute) and node.attr in FORBIDDEN_NAMES:
            found.append((filename, node.lineno, node.attr))
        elif isinstance(node, ast.alias) and node.name.split('.')[-1] in FORBIDDEN_NAMES:
            found.append((filename, getattr(node, 'lineno', 0), node.name))
    return found


def controller_sources(repo_root):
    for package in CONTROLLER_PACKAGES:
        for path in sorted((repo_root / package / package).rglob('*.py')):
            yield path


def test_the_checker_catches_a_planted_violation():
    assert violations("sub = node.create_subscription(Odometry, 'ground_truth/odom', cb, 10)")
    assert violations('from aifi_msgs_py.topics import GROUND_TRUTH_ODOM')
    assert violations('t = topics.GROUND_TRUTH_ODOM')
    assert violations('bump = convert.bump_from_marker(msg)')
    assert not violations("sub = node.create_subscription(Range, 'ir/front', cb, 10)")


def test_no_controller_module_names_the_overhead_camera(repo_root):
    sources = list(controller_sources(repo_root))
    assert sources, 'the controller packages have no modules?'
    found = [v for path in sources for v in violations(path.read_text(), str(path))]
    assert not found, found


def _controller_node_classes():
    from rclpy.node import Node
    classes = []
    for package in CONTROLLER_PACKAGES:
        pkg = importlib.import_module(package)
        for info in pkgutil.walk_packages(pkg.__path__, package + '.'):
            module = importlib.import_module(info.name)
            for _, cls in inspect.getmembers(module, inspect.isclass):
                if issubclass(cls, Node) and cls.__module__ == module.__name__:
                    classes.append(cls)
    return classes


@pytest.mark.ros
def test_no_controller_node_subscribes_to_ground_truth(ros_context):
    forbidden = topics.CONTROLLER_FORBIDDEN_TOPICS
    assert topics.GROUND_TRUTH_ODOM in forbidden and topics.GROUND_TRUTH_BUMPS in forbidden
    for cls in _controller_node_classes():
        node = cls(context=ros_context, namespace='aifi')
        try:
            subscribed = {s.topic_name for s in node.subscriptions}
            assert not any(t.endswith(f) for t in subscribed for f in forbidden), \
                (cls, subscribed)
        finally:
            node.destroy_node()
