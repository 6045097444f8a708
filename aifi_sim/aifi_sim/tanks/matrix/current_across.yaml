# The default 3 x 2 m tank with a uniform current of 5 cm/s across it (-y).
tank: {length: 3.0, width: 2.0, depth: 1.0}
current: [0.0, -0.05]
