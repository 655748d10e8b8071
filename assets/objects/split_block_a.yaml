# The held half of the interlocked blocks (split_blocks): a printed 40 x 70 x 36 mm block with
# a 14 mm square peg on its +y face. It is the task object: the servo arm's bottleneck is
# attached to it, so all six faces carry distinct label prints for the matchers.
name: split_block_a
mjcf: split_block_a.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 71, size: 1024}
  - {name: peg, cube: true, pattern: uniform, seed: 73, rgb: [0.85, 0.75, 0.2], size: 64}
