# A wall hook on a post (hang_pan): static, fixed to the table; an 8 mm peg at 28 cm.
name: hook
mjcf: hook.xml
free: false
materials:
  - {name: print, cube: true, pattern: wood, seed: 83, rgb: [0.5, 0.36, 0.25], size: 256}
  - {name: peg, cube: true, pattern: uniform, seed: 84, rgb: [0.75, 0.75, 0.78], size: 64}
