<!-- Body contents of a jar instance (docs/examples/jar_lid); ${name} is the instance name. Frame
     at the centre of the bottom, z up. A 70 mm round body with a 30 mm neck 15 mm high on top,
     and on the +y side a handle: a plate 12 mm thick along y, 40 mm wide and 60 mm tall,
     standing on a low foot 5 cm out from the body. A gripper closes on the plate along y, so
     the jar's weight turns it about an axis in the pads' plane, which the pads resist; a fin
     thin along x instead let it swing 7 degrees about the pads' normal. The foot is 12 mm high,
     below the fingertips when the TCP is 5 cm above the table. -->
<geom name="${name}/body" type="cylinder" size="0.035 0.035" pos="0 0 0.035" material="${name}/glaze"
      mass="0.15" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/neck" type="cylinder" size="0.015 0.0075" pos="0 0 0.0775" material="${name}/glaze"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/foot" type="box" size="0.012 0.033 0.006" pos="0 0.058 0.006" material="${name}/glaze"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/handle" type="box" size="0.02 0.006 0.03" pos="0 0.085 0.042" material="${name}/glaze"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
