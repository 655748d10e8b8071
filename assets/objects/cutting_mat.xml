<!-- Body contents of a cutting_mat instance; ${name} is the instance name. A 3 mm board,
     260 x 160 mm, frame at the centre of its bottom face offset so that it coincides with the
     scissors' pivot in uncover_scissor (the mat spans x in [-0.135, 0.125]). 1 kg at friction 1
     on the table: the few newtons the cover's pull can exert never move it, so the scissors'
     position on it tells whether they were dragged. -->
<geom name="${name}/board" type="box" size="0.13 0.08 0.0015" pos="-0.005 0 0.0015" material="${name}/print"
      mass="1.0" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
