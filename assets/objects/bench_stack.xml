<!-- Body contents of a bench_stack instance (benchmark object, docs/bench-matchers.md); ${name} is the
     instance name. The object frame is at the centre of the bottom, so z = 0 stands it on the table. -->
<geom name="${name}/base" type="box" size="0.06 0.06 0.02" pos="0 0 0.02" material="${name}/base" mass="0.2" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/top" type="box" size="0.035 0.035 0.025" pos="0 0 0.065" euler="0 0 0.785398" material="${name}/top" mass="0.08" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
