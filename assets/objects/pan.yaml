# A pan with a holed handle (hang_pan): a printed 120 mm disc (the task object's texture for
# the matchers) and a vertical handle plate with a 14 mm square hole at its end. 0.11 kg: held
# by the handle it loads a gripper with 0.12 N m; it still sags ~5 deg in the pads (measured),
# which the script's hook pose allows for.
name: pan
mjcf: pan.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 81, size: 1024}
  - {name: handle, cube: true, pattern: speckle, seed: 82, rgb: [0.2, 0.2, 0.22], size: 128}
