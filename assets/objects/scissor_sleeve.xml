<!-- Body contents of a scissor_sleeve instance; ${name} is the instance name. A 100 mm long
     cover over the scissors' blades, frame at the level of the blades' bottom face, 50 mm
     behind the outer face of its closed end; long axis x (the blades' direction). An inverted U: a printed
     top block 34 mm wide, two 5 mm side walls with 1 mm play either side of the 22 mm blades
     (ending 1 mm above the support, so that the cover's whole weight rests on the blades), a
     rubber lining under the top that lies on the blades (friction 1.5, priority="2" so that it
     rules the lining-blade contact) and an end cap beyond the blades' tip. -->
<geom name="${name}/top" type="box" size="0.045 0.017 0.009" pos="0 0 0.015" material="${name}/print"
      mass="0.2" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/lining" type="box" size="0.045 0.012 0.001" pos="0 0 0.005" material="${name}/lining"
      mass="0.01" friction="1.5 0.02 0.002" priority="2" contype="2" conaffinity="3"/>
<geom name="${name}/wall_yp" type="box" size="0.045 0.0025 0.0025" pos="0 0.0145 0.0035" material="${name}/print"
      mass="0.015" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/wall_yn" type="box" size="0.045 0.0025 0.0025" pos="0 -0.0145 0.0035" material="${name}/print"
      mass="0.015" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/cap" type="box" size="0.0025 0.017 0.0115" pos="0.0475 0 0.0125" material="${name}/print"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
