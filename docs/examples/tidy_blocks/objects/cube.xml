<!-- Body contents of a cube instance (docs/examples/tidy_blocks): a 30 mm cube, frame at the
     centre of its bottom face. 60 g: the 50 mm gripper closes on it with 10 mm of play per pad. -->
<geom name="${name}/cube" type="box" size="0.015 0.015 0.015" pos="0 0 0.015" material="${name}/print"
      mass="0.06" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
