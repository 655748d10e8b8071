# The right arm's piece (the task object): an L, so that it has one pose that looks like it.
name: piece
mjcf: l_piece.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 301, size: 512}
