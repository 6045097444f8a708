"""Process environment defaults shared by every Aifi executable.

DDS discovery multicasts on the LAN unless told otherwise; this machine (and
the lab's) may only talk on loopback by default. Every ``main()`` calls
:func:`confine_dds` before ``rclpy.init`` so that ``ros2 run``, the ``aifi``
launcher and the tests all stay on this host. A user's own setting wins, which
is how a multi-machine setup (real fish's onboard computer + workstation)
opens discovery: ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``.
"""

import os

DISCOVERY_RANGE_VARIABLE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
DEFAULT_DISCOVERY_RANGE = 'LOCALHOST'


def confine_dds(environ=None):
    """Default ``ROS_AUTOMATIC_DISCOVERY_RANGE`` to ``LOCALHOST``; return the value in force."""
    environ = os.environ if environ is None else environ
    return environ.setdefault(DISCOVERY_RANGE_VARIABLE, DEFAULT_DISCOVERY_RANGE)
