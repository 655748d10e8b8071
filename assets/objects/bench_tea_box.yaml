# A tall tea carton: printed labels, different on each face.
name: bench_tea_box
mjcf: bench_tea_box.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 21, size: 1024}
