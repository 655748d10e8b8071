<!-- Body contents of the mat (docs/examples/tidy_blocks): a 3 mm board, 160 x 220 mm, frame at
     the centre of its bottom face. 1 kg: an object set down on it never moves it. -->
<geom name="${name}/board" type="box" size="0.08 0.11 0.0015" pos="0 0 0.0015" material="${name}/print"
      mass="1.0" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
