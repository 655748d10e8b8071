# A weighted protective cover over a pair of scissors' blades (uncover_scissor): printed all
# over for the cameras, 0.25 kg resting on the blades on a rubber lining.
name: scissor_sleeve
mjcf: scissor_sleeve.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 71, size: 1024}
  - {name: lining, cube: true, pattern: uniform, seed: 64, rgb: [0.2, 0.2, 0.22], size: 64}
