# A compound: a square printed base with a smaller box on top, turned by 45 degrees.
name: bench_stack
mjcf: bench_stack.xml
free: true
materials:
  - {name: base, cube: true, pattern: label, seed: 101, size: 1024}
  - {name: top, cube: true, pattern: label, seed: 102, size: 512}
