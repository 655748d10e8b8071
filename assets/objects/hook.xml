<!-- Body contents of a hook instance (static: no free joint); ${name} is the instance name.
     Frame at the centre of the base's bottom face. A 20 mm square post 30 cm tall on a base
     plate, and an 8 mm peg 14 cm long sticking out of it horizontally towards -x at z = 0.28,
     its tip at x = -0.15: a pan hung 9 cm from the post clears it with its 60 mm radius, and
     its lowest point stays 5 cm above the table. The peg has rolling friction (condim 6,
     0.02 m): released level, the pan swings on it; without it MuJoCo's near-lossless pivot let
     the pan swing over the top for seconds and jam twisted (measured); with it the swing dies
     within ~1.5 s, 1-5 deg from vertical. -->
<geom name="${name}/base" type="box" size="0.05 0.05 0.005" pos="0 0 0.005" material="${name}/print"
      friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/post" type="box" size="0.01 0.01 0.15" pos="0 0 0.15" material="${name}/print"
      friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/peg" type="cylinder" size="0.004" fromto="-0.01 0 0.28 -0.15 0 0.28" material="${name}/peg"
      condim="6" friction="1.0 0.01 0.02" contype="2" conaffinity="3"/>
