<!-- Body contents of a scissors instance; ${name} is the instance name. Closed scissors lying
     flat, frame at the pivot on the bottom face; the blades point along +x. Blades: one flat
     steel box 22 mm wide, 4 mm thick, from x = -0.005 to the tip at x = 0.10. Behind the pivot
     a 12 mm wide, 20 mm tall shank (x in [-0.07, -0.01]) is where a gripper holds them (closing
     along y), and two flat 4 mm finger loops behind it stay 5 mm below the finger tips of a
     gripper on the shank. The blades and the shank's foot are the only geoms on the support;
     they carry priority="1" so that their low friction (0.2, polished steel and a felt foot)
     rules those contacts: the scissors slide easily, which is why they must be held. -->
<geom name="${name}/blade" type="box" size="0.0525 0.011 0.002" pos="0.0475 0 0.002" material="${name}/steel"
      mass="0.03" friction="0.2 0.01 0.001" priority="1" contype="2" conaffinity="3"/>
<geom name="${name}/pivot" type="cylinder" size="0.006 0.002" pos="0 0 0.006" material="${name}/steel"
      mass="0.002" friction="0.2 0.01 0.001" priority="1" contype="2" conaffinity="3"/>
<geom name="${name}/shank" type="box" size="0.03 0.006 0.01" pos="-0.04 0 0.011" material="${name}/print"
      mass="0.03" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/foot" type="box" size="0.03 0.006 0.0005" pos="-0.04 0 0.0005" material="${name}/print"
      mass="0.001" friction="0.2 0.01 0.001" priority="1" contype="2" conaffinity="3"/>
<geom name="${name}/loop_a" type="box" size="0.02 0.013 0.002" pos="-0.09 0.017 0.003" material="${name}/print"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/loop_b" type="box" size="0.02 0.013 0.002" pos="-0.09 -0.017 0.003" material="${name}/print"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
