"""The simulated Aifi: a pymunk 2D hydrodynamic stand-in with a depth model.

Core modules (no rclpy): :mod:`~aifi_sim.config` (every physical and sensor
setting, with its range), :mod:`~aifi_sim.tank` (the tank and its YAML file),
:mod:`~aifi_sim.hydro` (the drag model), :mod:`~aifi_sim.fish` (body, servos,
pump, centre of gravity), :mod:`~aifi_sim.sensors`, :mod:`~aifi_sim.world`
(the :class:`~aifi_sim.world.Simulator`), :mod:`~aifi_sim.tail_beat` (a
scripted travelling wave). Nodes: :mod:`~aifi_sim.sim_node` (the driver) and
:mod:`~aifi_sim.tail_beat_node`.
"""
