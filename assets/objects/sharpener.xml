<!-- Body contents of a sharpener instance; ${name} is the instance name. Frame at the centre of
     the bottom face; long axis y. The solid block at y in [0, 0.06] is where a gripper holds it;
     the section at y in [-0.05, 0] has a vertical square hole of 11 mm side centred at
     (0, -0.025), open at the top (z = 0.03) with its floor at z = 0.006: 18 mm deep for a
     pencil tip. The hole is built from four walls because MuJoCo has no concave primitives. -->
<geom name="${name}/block" type="box" size="0.013 0.03 0.015" pos="0 0.03 0.015" material="${name}/print"
      mass="0.06" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/floor" type="box" size="0.013 0.025 0.003" pos="0 -0.025 0.003" material="${name}/print"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/wall_xp" type="box" size="0.00375 0.025 0.012" pos="0.00925 -0.025 0.018" material="${name}/wall_xp"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/wall_xn" type="box" size="0.00375 0.025 0.012" pos="-0.00925 -0.025 0.018" material="${name}/wall_xn"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/wall_yp" type="box" size="0.0055 0.00975 0.012" pos="0 -0.00975 0.018" material="${name}/wall_yp"
      mass="0.005" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/wall_yn" type="box" size="0.0055 0.00975 0.012" pos="0 -0.04025 0.018" material="${name}/wall_yn"
      mass="0.005" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
