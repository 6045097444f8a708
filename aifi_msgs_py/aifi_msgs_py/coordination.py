"""The coordination parameters that more than one layer needs: owner, names, defaults.

The coordination parameters belong to the behaviour layer ("it changes the
coordination parameters which are used to coordinate all individual behaviours",
chapter 6.1): ``behaviour_node`` declares each once, from
:mod:`aifi_behaviours.params`. Whatever else needs one (the planner's events, the
desired path ``sim_node`` draws) follows it from there at run time, through
``/parameter_events`` and ``get_parameters``
(:class:`aifi_msgs_py.ros.remote_params.RemoteParameters`), and until it has heard
uses the default below, the same one the behaviour layer declares. The layers
never import each other, so the defaults they share live here (core: no rclpy).
"""

SOURCE_NODE = 'behaviour_node'   # the node that declares them, in each fish's namespace

APPOINTED_DISTANCE = 'follow_wall.appointed_distance'   # its ROS parameter name there
APPOINTED_DISTANCE_DEFAULT = 0.30   # m, between the right IR and the wall
APPOINTED_DISTANCE_RANGE = (0.08, 0.35)

DESIRED_DEPTH = 'keep_level.desired_depth'
DESIRED_DEPTH_DEFAULT = 0.5   # m below the surface
DESIRED_DEPTH_RANGE = (0.1, 0.9)
