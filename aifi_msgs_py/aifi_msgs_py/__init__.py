"""Interfaces of the Aifi node graph, in one place (docs/design.md: topics).

* :mod:`aifi_msgs_py.topics` — topic and service names, relative to the fish's
  namespace, and the QoS each one uses (as plain specs);
* :mod:`aifi_msgs_py.enums` — swim patterns, behaviours, level actions;
* :mod:`aifi_msgs_py.readings` — the typed dataclasses the cores exchange;
* :mod:`aifi_msgs_py.convert` — converters between those dataclasses and the
  standard ROS messages (the only module here that imports message types);
* :mod:`aifi_msgs_py.ros` — the helpers for nodes, the only part that imports ``rclpy``:
  QoS profiles, parameters, control ticks, other nodes' parameters, service calls and
  the executables' main loop;
* :mod:`aifi_msgs_py.env` — the loopback-only DDS default every executable applies.

No custom ``.msg`` packages exist: every topic uses a standard message and
:mod:`aifi_msgs_py.convert` documents how its fields are used.
"""
