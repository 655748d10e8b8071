# A toy block printed with a two-colour checkerboard (repetitive texture).
name: bench_checker_block
mjcf: bench_checker_block.xml
free: true
materials:
  - {name: print, cube: true, pattern: checker, seed: 61, size: 256}
