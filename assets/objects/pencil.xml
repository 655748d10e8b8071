<!-- Body contents of a pencil instance; ${name} is the instance name. A square-section
     (carpenter's) pencil, 7 mm across and 100 mm long, frame at its centre, z along the pencil
     with the sharpened tip at -z. Square rather than round: box-box contacts give the pads
     several contact points, so the grasp holds the pencil's orientation. -->
<geom name="${name}/body" type="box" size="0.0035 0.0035 0.05" pos="0 0 0" material="${name}/paint"
      mass="0.008" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/tip" type="box" size="0.002 0.002 0.005" pos="0 0 -0.055" material="${name}/wood"
      mass="0.001" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
