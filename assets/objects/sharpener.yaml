# A desk pencil sharpener (insert_pencil): a printed block to hold and an 11 mm square hole
# (2 mm clearance per side around the 7 mm pencil).
name: sharpener
mjcf: sharpener.xml
free: true
# Each geom of the hole's walls has its own print: with one cube material every geom shows the
# whole face image squeezed to its own size, so the four wall tops repeated the block's print
# (ambiguous matches for the wrist camera's features). Measured in stage 3 on insert_pencil seed 1:
# 43 matches / 41 inliers per frame with the one print, 49 / 47 with these.
materials:
  - {name: print, cube: true, pattern: label, seed: 31, size: 512}
  - {name: wall_xp, cube: true, pattern: label, seed: 32, size: 256}
  - {name: wall_xn, cube: true, pattern: label, seed: 33, size: 256}
  - {name: wall_yp, cube: true, pattern: label, seed: 34, size: 256}
  - {name: wall_yn, cube: true, pattern: label, seed: 35, size: 256}
