world: [1, 2
