# Closed scissors (uncover_scissor): steel blades, a printed shank to hold and two flat finger
# loops. 81 g on low-friction (0.2) contacts: the 0.25 kg cover's grip on the blades drags them.
name: scissors
mjcf: scissors.xml
free: true
materials:
  - {name: steel, cube: true, pattern: speckle, seed: 61, rgb: [0.7, 0.72, 0.75], size: 128}
  - {name: print, cube: true, pattern: label, seed: 62, size: 512}
