# A square-section pencil (insert_pencil), held by the servo arm from the start.
name: pencil
mjcf: pencil.xml
free: true
materials:
  - {name: paint, cube: true, pattern: speckle, seed: 41, rgb: [0.95, 0.75, 0.1], size: 128}
  - {name: wood, cube: true, pattern: wood, seed: 42, rgb: [0.8, 0.62, 0.42], size: 64}
