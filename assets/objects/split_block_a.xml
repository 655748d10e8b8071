<!-- Body contents of a split_block_a instance; ${name} is the instance name. Frame at the
     centre of the bottom face; long axis y. A 40 x 70 x 36 mm printed block (x, y, z) that a
     gripper takes across x, and on its +y face a 14 mm square peg 24 mm long, centred 18 mm up,
     that interlocks with split_block_b's blind hole (0.75 mm of clearance per side). The peg
     carries priority="1" so that its low friction (0.3, smooth plastic) rules the peg-hole
     contacts: the blocks come apart with a straight pull of a few newtons, but only along y. -->
<geom name="${name}/body" type="box" size="0.02 0.035 0.018" pos="0 0 0.018" material="${name}/print"
      mass="0.12" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/peg" type="box" size="0.007 0.012 0.007" pos="0 0.047 0.018" material="${name}/peg"
      mass="0.005" friction="0.3 0.01 0.001" priority="1" contype="2" conaffinity="3"/>
