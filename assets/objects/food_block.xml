<!-- Body contents of a food_block instance; ${name} is the instance name. A 24 mm cube (a piece
     of tofu), frame at its centre. -->
<geom name="${name}/cube" type="box" size="0.012 0.012 0.012" pos="0 0 0" material="${name}/print"
      mass="0.015" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
