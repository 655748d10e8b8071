<!-- Body contents of a bench_l_block instance (benchmark object, docs/bench-matchers.md); ${name} is the
     instance name. The object frame is at the centre of the bottom, so z = 0 stands it on the table. -->
<geom name="${name}/long" type="box" size="0.07 0.025 0.03" pos="0 0 0.03" material="${name}/print" mass="0.15" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/arm" type="box" size="0.025 0.035 0.03" pos="0.045 0.06 0.03" material="${name}/side" mass="0.08" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
