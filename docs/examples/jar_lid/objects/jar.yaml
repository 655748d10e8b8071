# A plain jar (docs/examples/jar_lid): one blue glaze, no print, as real jars, mugs and machined
# parts often are. The wrist camera finds few features on it; odil servoes on its shape.
name: jar
mjcf: jar.xml
free: true
materials:
  - {name: glaze, cube: true, pattern: uniform, seed: 201, rgb: [0.16, 0.32, 0.78], size: 64}
