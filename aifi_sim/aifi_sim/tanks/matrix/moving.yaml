# The default 3 x 2 m tank with a fish-sized obstacle swimming a loop across it, through
# the border path at both long walls.
tank: {length: 3.0, width: 2.0, depth: 1.0}
moving_obstacles:
  - {radius: 0.06, speed: 0.08, waypoints: [[1.0, 0.2], [1.0, 1.8], [2.0, 1.8], [2.0, 0.2]]}
