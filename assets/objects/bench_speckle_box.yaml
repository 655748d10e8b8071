# A low box with a granite-like speckle print (no straight edges in the texture).
name: bench_speckle_box
mjcf: bench_speckle_box.xml
free: true
materials:
  - {name: print, cube: true, pattern: speckle, seed: 91, size: 512}
