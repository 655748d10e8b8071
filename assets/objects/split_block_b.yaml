# The pulled half of the interlocked blocks (split_blocks): a 36 x 60 x 36 mm block with a
# blind 15.5 mm square hole that split_block_a's peg sits in. 60 g, so that it hangs on the peg
# while the other block is carried.
name: split_block_b
mjcf: split_block_b.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 72, size: 512}
