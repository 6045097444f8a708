# 3.5 x 2.5 m with a post by the wall and a uniform current of 5 cm/s from the north-east.
tank: {length: 3.5, width: 2.5, depth: 1.0}
current: [-0.0353, -0.0353]
static_obstacles:
  - {shape: circle, x: 2.5, y: 0.25, radius: 0.06}
