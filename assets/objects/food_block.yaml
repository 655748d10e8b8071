# A 24 mm cube (place_in_cooker), held by the servo arm from the start.
name: food_block
mjcf: food_block.xml
free: true
materials:
  - {name: print, cube: true, pattern: speckle, seed: 54, rgb: [0.93, 0.9, 0.8], size: 128}
