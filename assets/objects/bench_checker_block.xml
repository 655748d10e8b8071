<!-- Body contents of a bench_checker_block instance (benchmark object, docs/bench-matchers.md); ${name} is the
     instance name. The object frame is at the centre of the bottom, so z = 0 stands it on the table. -->
<geom name="${name}/block" type="box" size="0.045 0.045 0.045" pos="0 0 0.045" material="${name}/print" mass="0.1" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
