<!-- Body contents of a bench_book instance (benchmark object, docs/bench-matchers.md); ${name} is the
     instance name. The object frame is at the centre of the bottom, so z = 0 stands it on the table. -->
<geom name="${name}/book" type="box" size="0.08 0.055 0.015" pos="0 0 0.015" material="${name}/print" mass="0.4" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
