# The default tank with a post near the long wall at y = 0, in the path of a
# fish following the border (the chapter's Figure 6.7 obstacle near B1).
tank: {length: 3.0, width: 2.0, depth: 1.0}
current: [0.0, 0.0]
static_obstacles:
  - {shape: circle, x: 1.5, y: 0.25, radius: 0.06}
moving_obstacles: []
