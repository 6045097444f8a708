# The default tank with a step and a ledge rising from the bottom along the long
# wall at y = 0, under the path of a fish following the border wall-on-the-right
# (heading +x there): the vertical MDP's task (docs/tanks.md). At keep-level's
# default 0.5 m the fish's underside (0.6 m: the head is 0.2 m high) clears the
# step (top 0.72 m; the down IR reads about 0.12 m, near the bottom) but strikes
# the ledge (top 0.58 m), whose side its IRs, at 0.5 m, do not see: it must rise
# to pass over the ledge, and come down to its depth after it.
tank: {length: 3.0, width: 2.0, depth: 1.0}
current: [0.0, 0.0]
static_obstacles:
  - {shape: box, x: 1.2, y: 0.35, length: 1.2, width: 0.7, top: 0.72}   # the step
  - {shape: box, x: 2.15, y: 0.35, length: 0.7, width: 0.7, top: 0.58}  # the ledge
moving_obstacles: []
