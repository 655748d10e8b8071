<!-- Body contents of a bench_jar instance (benchmark object, docs/bench-matchers.md); ${name} is the
     instance name. The object frame is at the centre of the bottom, so z = 0 stands it on the table. -->
<geom name="${name}/jar" type="cylinder" size="0.05 0.04" pos="0 0 0.04" material="${name}/glass" mass="0.3" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/lid" type="cylinder" size="0.052 0.008" pos="0 0 0.088" material="${name}/lid" mass="0.03" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
