# The jar's lid (docs/examples/jar_lid), plain too; held by the servo arm from the start.
name: lid
mjcf: lid.xml
free: true
materials:
  - {name: paint, cube: true, pattern: uniform, seed: 202, rgb: [0.85, 0.85, 0.82], size: 64}
