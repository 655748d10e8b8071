# An L-shaped compound of two printed boxes.
name: bench_l_block
mjcf: bench_l_block.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 71, size: 1024}
  - {name: side, cube: true, pattern: label, seed: 72, size: 512}
