# The largest tank of the matrix: 6 x 4 m, still water, no obstacles.
tank: {length: 6.0, width: 4.0, depth: 1.0}
