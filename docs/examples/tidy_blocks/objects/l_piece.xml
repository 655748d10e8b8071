<!-- Body contents of the L piece (docs/examples/tidy_blocks): a 100 x 30 x 30 mm bar along x with
     a 30 x 40 mm arm sticking out towards +y at its +x end, frame at the centre of the bar's bottom
     face. Not symmetric, so the global registration finds one pose (a cube has 24 that look the
     same); the gripper closes across the bar's 30 mm at its middle, clear of the arm. -->
<geom name="${name}/bar" type="box" size="0.05 0.015 0.015" pos="0 0 0.015" material="${name}/print"
      mass="0.06" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/arm" type="box" size="0.015 0.02 0.015" pos="0.035 0.035 0.015" material="${name}/print"
      mass="0.024" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
