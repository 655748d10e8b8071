# The left arm's 30 mm cube, with a print of its own.
name: cube
mjcf: cube.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 302, size: 512}
