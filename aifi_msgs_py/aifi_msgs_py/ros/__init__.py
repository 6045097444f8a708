"""The helpers for nodes, which import ``rclpy`` (the rest of :mod:`aifi_msgs_py` does not,
so the cores use it without ROS):

* :mod:`aifi_msgs_py.ros.qos` — the topics' QoS specs as ``rclpy`` profiles;
* :mod:`aifi_msgs_py.ros.params` — ROS parameters declared, checked and served from the
  ranged settings;
* :mod:`aifi_msgs_py.ros.ticks` — control ticks on simulated time, and the lockstep answer;
* :mod:`aifi_msgs_py.ros.remote_params` — following and setting another node's parameters;
* :mod:`aifi_msgs_py.ros.calls` — service calls that survive a lost answer;
* :mod:`aifi_msgs_py.ros.runtime` — the executables' main loop, executors, start errors.
"""
