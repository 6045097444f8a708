# A long lane of still water for measuring the steady cruise speed
# (aifi_learning.experiments.training.swim_objectives: cruise_speed, efficiency). The fish starts
# at x = 0.6 m, y = 5 m heading along the lane and swims 30 s (25 s to settle, 5 s
# measured). The fastest cruise inside the parameter ranges (about 1.4 m/s, 3 Hz on the
# reactive model) covers under 46 m in that time; the waves the learnings visit drift
# under 1 m sideways. Only waves of large amplitude at high frequency swim in curves
# wide enough (several metres) to reach the side walls.
tank: {length: 50.0, width: 10.0, depth: 1.0}
current: [0.0, 0.0]
static_obstacles: []
moving_obstacles: []
