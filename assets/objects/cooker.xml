<!-- Body contents of a cooker instance; ${name} is the instance name. Frame at the centre of
     the bottom face. A 110 x 110 x 60 mm rice-cooker body with a 30 mm square well open at the
     top (z = 0.06), its floor at z = 0.015: 45 mm deep. The well is built from a base slab and
     four blocks around the opening because MuJoCo has no concave primitives. The wide printed
     top around the lid is what the cameras match on. -->
<geom name="${name}/base" type="box" size="0.055 0.055 0.0075" pos="0 0 0.0075" material="${name}/print"
      mass="0.4" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/side_xp" type="box" size="0.02 0.055 0.0225" pos="0.035 0 0.0375" material="${name}/print"
      mass="0.4" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/side_xn" type="box" size="0.02 0.055 0.0225" pos="-0.035 0 0.0375" material="${name}/print"
      mass="0.4" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/side_yp" type="box" size="0.015 0.02 0.0225" pos="0 0.035 0.0375" material="${name}/print"
      mass="0.15" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/side_yn" type="box" size="0.015 0.02 0.0225" pos="0 -0.035 0.0375" material="${name}/print"
      mass="0.15" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
