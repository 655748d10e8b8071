# The example's object: the built-in rack's geometry (its MJCF fragment, referenced by a path
# relative to this file) with a print of its own. A fragment can be any MJCF body content;
# docs/scenes.md lists the conventions (${name} placeholders, contype/conaffinity).
name: tray
mjcf: ../../../../assets/objects/rack.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 121, size: 1024}
  - {name: frame, cube: true, pattern: speckle, seed: 122, rgb: [0.35, 0.4, 0.5], size: 128}
  - {name: handle, cube: true, pattern: uniform, seed: 123, rgb: [0.2, 0.6, 0.3], size: 64}
