"""Process environment defaults shared by every Aifi executable.

DDS discovery multicasts on the LAN unless told otherwise; this machine (and
the lab's) may only talk on loopback by default. Every ``main()`` calls
:func:`confine_dds` before ``rclpy.init`` so that ``ros2 run``, the ``aifi``
launcher and the tests all stay on this host. A user's own setting wins, which
is how a multi-machine setup (real fish's onboard computer + workstation)
opens discovery: ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``.

The same call points Fast DDS at the project's writer defaults
(``fastdds_profiles.xml`` beside this module: a heartbeat every 100 ms, so that a
reliable reader that missed a sample gets it again within the run), unless the user
names a profiles file of their own in ``FASTRTPS_DEFAULT_PROFILES_FILE``.
"""

import os
from pathlib import Path

DISCOVERY_RANGE_VARIABLE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
DEFAULT_DISCOVERY_RANGE = 'LOCALHOST'
FASTDDS_PROFILES_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'  # Fast DDS 2.x, as in Jazzy
FASTDDS_PROFILES = Path(__file__).with_name('fastdds_profiles.xml')


def confine_dds(environ=None):
    """Default ``ROS_AUTOMATIC_DISCOVERY_RANGE`` to ``LOCALHOST`` and Fast DDS's profiles
    file to the project's, in ``environ`` (``os.environ`` by default: call it before
    ``rclpy.init``; a child's environment: before starting it); return the discovery
    range in force."""
    environ = os.environ if environ is None else environ
    environ.setdefault(FASTDDS_PROFILES_VARIABLE, str(FASTDDS_PROFILES))
    return environ.setdefault(DISCOVERY_RANGE_VARIABLE, DEFAULT_DISCOVERY_RANGE)
