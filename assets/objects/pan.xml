<!-- Body contents of a pan instance; ${name} is the instance name. Frame at the centre of the
     disc's bottom face; the handle points along +y. A printed 120 mm disc 15 mm thick and a
     vertical handle plate (12 mm thick along x, 34 mm tall, from the disc to y = 0.174) with a
     14 mm square hole through it along x at its end, centred at (0, 0.155, 0.019): an 8 mm peg
     through the hole has 3 mm of play per side. 0.108 kg (disc 80 g): held by the handle 11 cm
     from its weight it sags ~5 deg in the pads (with a 160 g disc 7.5 deg, which lifted the
     hole 4.4 mm: onto the peg's tip). MuJoCo has no concave primitives: the plate is a
     neck, two bars above and below the hole and an end piece. The pan stands on four 1 mm
     feet under the disc (whose bottom is 0.5 mm above the frame's plane), and the plate's bottom
     is 2 mm above that plane. Why feet: MuJoCo 2.2 makes one contact point between a cylinder
     and a box, so on a 6dof+ support (a box) the bare disc rocked and crept downhill at ~8 mm/s
     even at 24 deg with friction 1.2, and turned 9 deg at 0.5 deg; box feet give each a face
     contact (measured in tasks_test, TestPlacement.TiltedObjectsRestOnTheirSupport). -->
<geom name="${name}/disc" type="cylinder" size="0.06 0.0075" pos="0 0 0.008" material="${name}/print"
      mass="0.076" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/foot_px" type="box" size="0.005 0.005 0.0005" pos="0.042 0 0.0005" material="${name}/handle"
      mass="0.001" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/foot_nx" type="box" size="0.005 0.005 0.0005" pos="-0.042 0 0.0005" material="${name}/handle"
      mass="0.001" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/foot_py" type="box" size="0.005 0.005 0.0005" pos="0 0.042 0.0005" material="${name}/handle"
      mass="0.001" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/foot_ny" type="box" size="0.005 0.005 0.0005" pos="0 -0.042 0.0005" material="${name}/handle"
      mass="0.001" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/neck" type="box" size="0.006 0.0465 0.017" pos="0 0.1015 0.019" material="${name}/handle"
      mass="0.02" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/bar_top" type="box" size="0.006 0.007 0.005" pos="0 0.155 0.031" material="${name}/handle"
      mass="0.002" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/bar_bottom" type="box" size="0.006 0.007 0.005" pos="0 0.155 0.007" material="${name}/handle"
      mass="0.002" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/end" type="box" size="0.006 0.006 0.017" pos="0 0.168 0.019" material="${name}/handle"
      mass="0.004" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
