"""Test-session setup shared by every test.

* DDS never leaves this host: ``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to
  ``LOCALHOST`` before anything can create an rclpy context (a user's own
  setting wins).
* One ROS domain id is reserved for the whole run with
  ``domain_coordinator.domain_id()`` and exported as ``ROS_DOMAIN_ID`` so that
  subprocesses inherit it, unless the user set ``ROS_DOMAIN_ID`` already. Test
  runs side by side on one machine then do not hear each other.
* ``ros_context``: a fresh ``rclpy.context.Context`` per test, as in rclpy's
  own tests. Tests that use it are marked ``ros`` automatically.
"""

import os
import sys
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

import pytest  # noqa: E402

TESTS_DIR = Path(__file__).resolve().parent
if str(TESTS_DIR) not in sys.path:
    sys.path.insert(0, str(TESTS_DIR))

import rostest_utils  # noqa: E402

REPO_ROOT = TESTS_DIR.parent


@pytest.fixture(scope='session', autouse=True)
def ros_domain_id():
    """The ROS domain id of this test run (int), also in ``os.environ['ROS_DOMAIN_ID']``."""
    preset = os.environ.get('ROS_DOMAIN_ID', '').strip()
    if preset:
        yield int(preset)
        return
    try:
        import domain_coordinator
    except ImportError:
        # No ROS in this environment: nothing can join a DDS domain anyway.
        yield None
        return
    with domain_coordinator.domain_id() as domain_id:
        os.environ['ROS_DOMAIN_ID'] = str(domain_id)
        try:
            yield domain_id
        finally:
            if os.environ.get('ROS_DOMAIN_ID') == str(domain_id):
                del os.environ['ROS_DOMAIN_ID']


@pytest.fixture
def ros_context(ros_domain_id):
    """A fresh, initialised ``rclpy.context.Context``, shut down after the test."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.context import Context

    context = Context()
    if ros_domain_id is None:
        rclpy.init(context=context)
    else:
        rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture
def spin_until():
    """``spin_until(executor, predicate, timeout_s) -> bool`` (see rostest_utils)."""
    return rostest_utils.spin_until


@pytest.fixture(scope='session')
def repo_root():
    """The repository root (where the aifi_* package folders are)."""
    return REPO_ROOT


def pytest_collection_modifyitems(config, items):
    for item in items:
        if 'ros_context' in getattr(item, 'fixturenames', ()):
            item.add_marker(pytest.mark.ros)
