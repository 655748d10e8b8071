# A bottle: a printed body and a narrow neck.
name: bench_bottle
mjcf: bench_bottle.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 81, size: 1024}
  - {name: cap, cube: true, pattern: speckle, seed: 82, size: 128}
