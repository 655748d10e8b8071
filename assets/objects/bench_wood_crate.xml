<!-- Body contents of a bench_wood_crate instance (benchmark object, docs/bench-matchers.md); ${name}
     is the instance name. The object frame is at the centre of the bottom, so z = 0 stands it on
     the table. The sticker is a 2 mm slab on the top face, off centre. -->
<geom name="${name}/crate" type="box" size="0.065 0.045 0.035" pos="0 0 0.035" material="${name}/wood" mass="0.3" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/sticker" type="box" size="0.03 0.022 0.001" pos="0.015 0.01 0.071" material="${name}/sticker" mass="0.001" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
