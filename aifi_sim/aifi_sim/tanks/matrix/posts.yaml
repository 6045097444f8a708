# 4 x 2.5 m with two posts in the border path: one by a long wall, one by a short wall.
tank: {length: 4.0, width: 2.5, depth: 1.0}
static_obstacles:
  - {shape: circle, x: 2.0, y: 0.3, radius: 0.05}
  - {shape: circle, x: 3.7, y: 1.4, radius: 0.08}
