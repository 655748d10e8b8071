<!-- Body contents of a bench_bottle instance (benchmark object, docs/bench-matchers.md); ${name} is the
     instance name. The object frame is at the centre of the bottom, so z = 0 stands it on the table. -->
<geom name="${name}/body" type="cylinder" size="0.035 0.06" pos="0 0 0.06" material="${name}/print" mass="0.3" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/neck" type="cylinder" size="0.014 0.025" pos="0 0 0.145" material="${name}/cap" mass="0.03" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
