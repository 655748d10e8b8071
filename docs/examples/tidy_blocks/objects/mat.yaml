# Where the objects are put away: a board that stays where it is in every test.
name: mat
mjcf: mat.xml
free: true
materials:
  - {name: print, cube: true, pattern: speckle, seed: 303, rgb: [0.3, 0.45, 0.35], size: 128}
