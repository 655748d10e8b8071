<!-- Body contents of a lid instance (docs/examples/jar_lid); ${name} is the instance name. Frame
     at the centre of the top plate's underside, z up. A 12 mm skirt of eight walls hangs below
     it: an octagon whose flats are 17 mm from the axis, over the jar's 15 mm neck (2 mm of play).
     The knob on top is 10 mm thick along x and 32 mm tall, so that the 25 mm from the pad
     centres to the fingertips stays clear of the plate when the TCP is 33 mm above it. -->
<geom name="${name}/plate" type="cylinder" size="0.023 0.002" pos="0 0 0.002" material="${name}/paint"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/knob" type="box" size="0.005 0.01 0.016" pos="0 0 0.02" material="${name}/paint"
      mass="0.006" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/skirt_0" type="box" size="0.002 0.0087 0.006" pos="0.01900 0.00000 -0.006" quat="1.000000 0 0 0.000000"
      material="${name}/paint" mass="0.002" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/skirt_1" type="box" size="0.002 0.0087 0.006" pos="0.01344 0.01344 -0.006" quat="0.923880 0 0 0.382683"
      material="${name}/paint" mass="0.002" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/skirt_2" type="box" size="0.002 0.0087 0.006" pos="0.00000 0.01900 -0.006" quat="0.707107 0 0 0.707107"
      material="${name}/paint" mass="0.002" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/skirt_3" type="box" size="0.002 0.0087 0.006" pos="-0.01344 0.01344 -0.006" quat="0.382683 0 0 0.923880"
      material="${name}/paint" mass="0.002" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/skirt_4" type="box" size="0.002 0.0087 0.006" pos="-0.01900 0.00000 -0.006" quat="0.000000 0 0 1.000000"
      material="${name}/paint" mass="0.002" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/skirt_5" type="box" size="0.002 0.0087 0.006" pos="-0.01344 -0.01344 -0.006" quat="-0.382683 0 0 0.923880"
      material="${name}/paint" mass="0.002" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/skirt_6" type="box" size="0.002 0.0087 0.006" pos="-0.00000 -0.01900 -0.006" quat="-0.707107 0 0 0.707107"
      material="${name}/paint" mass="0.002" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/skirt_7" type="box" size="0.002 0.0087 0.006" pos="0.01344 -0.01344 -0.006" quat="-0.923880 0 0 0.382683"
      material="${name}/paint" mass="0.002" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
