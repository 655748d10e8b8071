# The cooker's lid (place_in_cooker): a printed plate with a locating boss and a knob fin.
name: cooker_lid
mjcf: cooker_lid.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 52, size: 512}
  - {name: knob, cube: true, pattern: uniform, seed: 53, rgb: [0.15, 0.15, 0.18], size: 64}
