# A drink can: a printed label wrapped round a cylinder.
name: bench_can
mjcf: bench_can.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 41, size: 1024}
