<!-- Body contents of a cooker_lid instance; ${name} is the instance name. Frame at the centre of
     the plate's bottom face. A 50 x 50 x 6 mm plate that covers the cooker's 30 mm well, a
     26 mm square boss below it that sits in the well (2 mm play per side, so the lid stays
     centred), and a knob fin on top: 12 mm thick along x, 36 mm long along y, 22 mm tall, for a
     top-down grasp closing along x. -->
<geom name="${name}/plate" type="box" size="0.025 0.025 0.003" pos="0 0 0.003" material="${name}/print"
      mass="0.05" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/boss" type="box" size="0.013 0.013 0.003" pos="0 0 -0.003" material="${name}/print"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/knob" type="box" size="0.006 0.018 0.011" pos="0 0 0.017" material="${name}/knob"
      mass="0.02" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
