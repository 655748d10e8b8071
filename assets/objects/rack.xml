<!-- Body contents of a rack instance; ${name} is the instance name. Frame at the centre of the
     bottom face; the long axis is y, with a vertical handle fin at each end (y = +-0.16).
     A fin is 12 mm thick (along y) and 60 mm tall, so a 2 x 25 mm gripper closes on it with
     up to 19 mm of play per side; it stands on a bridge outside the tray so that the finger
     pads clear the tray's end walls by 1 cm when the TCP is 5 cm above the table. -->
<geom name="${name}/tray" type="box" size="0.07 0.13 0.004" pos="0 0 0.004" material="${name}/print"
      mass="0.72" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/rail_a" type="box" size="0.004 0.13 0.009" pos="0.066 0 0.013" material="${name}/frame"
      mass="0.03" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/rail_b" type="box" size="0.004 0.13 0.009" pos="-0.066 0 0.013" material="${name}/frame"
      mass="0.03" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/bar_a" type="box" size="0.062 0.004 0.004" pos="0 0.06 0.018" material="${name}/frame"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/bar_b" type="box" size="0.062 0.004 0.004" pos="0 -0.06 0.018" material="${name}/frame"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/end_a" type="box" size="0.07 0.004 0.011" pos="0 0.126 0.015" material="${name}/frame"
      mass="0.02" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/end_b" type="box" size="0.07 0.004 0.011" pos="0 -0.126 0.015" material="${name}/frame"
      mass="0.02" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/bridge_a" type="box" size="0.035 0.017 0.004" pos="0 0.147 0.011" material="${name}/frame"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/bridge_b" type="box" size="0.035 0.017 0.004" pos="0 -0.147 0.011" material="${name}/frame"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/handle_a" type="box" size="0.035 0.006 0.03" pos="0 0.16 0.045" material="${name}/handle"
      mass="0.02" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/handle_b" type="box" size="0.035 0.006 0.03" pos="0 -0.16 0.045" material="${name}/handle"
      mass="0.02" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
