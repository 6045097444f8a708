# 3.5 x 2.5 m with a box in the border path by the far long wall and one in open water.
tank: {length: 3.5, width: 2.5, depth: 1.0}
static_obstacles:
  - {shape: box, x: 1.6, y: 2.2, length: 0.2, width: 0.12, yaw: 0.3}
  - {shape: box, x: 1.0, y: 1.0, length: 0.4, width: 0.2, yaw: 0.8}
