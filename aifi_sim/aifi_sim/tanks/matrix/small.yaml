# The smallest tank of the matrix: 2 x 1.4 m, still water, no obstacles.
tank: {length: 2.0, width: 1.4, depth: 1.0}
