<!-- Body contents of a split_block_b instance; ${name} is the instance name. Frame at the
     centre of the bottom face; long axis y. A 36 x 60 x 36 mm block (x, y, z) with a blind
     15.5 mm square hole 26 mm deep in its -y face, centred 18 mm up: split_block_a's 14 mm peg
     fits it with 0.75 mm of play per side, so the blocks only separate by a pull along y
     (a 24 mm peg in a 26 mm hole tilts at most 3.6 deg before it binds). MuJoCo has no concave
     primitives: the hole is four walls in front of a solid back. -->
<geom name="${name}/back" type="box" size="0.018 0.017 0.018" pos="0 0.013 0.018" material="${name}/print"
      mass="0.035" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/wall_top" type="box" size="0.018 0.013 0.005125" pos="0 -0.017 0.030875" material="${name}/print"
      mass="0.008" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/wall_bottom" type="box" size="0.018 0.013 0.005125" pos="0 -0.017 0.005125" material="${name}/print"
      mass="0.008" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/wall_xp" type="box" size="0.005125 0.013 0.00775" pos="0.012875 -0.017 0.018" material="${name}/print"
      mass="0.0045" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/wall_xn" type="box" size="0.005125 0.013 0.00775" pos="-0.012875 -0.017 0.018" material="${name}/print"
      mass="0.0045" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
