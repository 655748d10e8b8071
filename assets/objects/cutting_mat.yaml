# A cutting mat under the scissors (uncover_scissor): the reference the scissors' drag is
# measured against.
name: cutting_mat
mjcf: cutting_mat.xml
free: true
materials:
  - {name: print, cube: true, pattern: speckle, seed: 65, rgb: [0.25, 0.45, 0.35], size: 256}
