# 4 x 2.5 m with a block jutting 0.3 m out of the long wall at y = 0: an outside corner,
# then an inside corner, in the border path.
tank: {length: 4.0, width: 2.5, depth: 1.0}
static_obstacles:
  - {shape: box, x: 2.0, y: 0.15, length: 0.4, width: 0.3}
