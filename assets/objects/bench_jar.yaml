# A speckled jar with a printed lid label (the camera sees mostly the lid from above).
name: bench_jar
mjcf: bench_jar.xml
free: true
materials:
  - {name: glass, cube: true, pattern: speckle, seed: 51, size: 512}
  - {name: lid, cube: true, pattern: label, seed: 52, size: 512}
