<!-- Body contents of a bench_speckle_box instance (benchmark object, docs/bench-matchers.md); ${name} is the
     instance name. The object frame is at the centre of the bottom, so z = 0 stands it on the table. -->
<geom name="${name}/box" type="box" size="0.06 0.04 0.025" pos="0 0 0.025" material="${name}/print" mass="0.2" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
