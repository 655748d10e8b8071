<!-- Body contents of a bench_can instance (benchmark object, docs/bench-matchers.md); ${name} is the
     instance name. The object frame is at the centre of the bottom, so z = 0 stands it on the table. -->
<geom name="${name}/can" type="cylinder" size="0.033 0.055" pos="0 0 0.055" material="${name}/print" mass="0.35" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
