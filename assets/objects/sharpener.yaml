# A desk pencil sharpener (insert_pencil): a printed block to hold and an 11 mm square hole
# (2 mm clearance per side around the 7 mm pencil).
name: sharpener
mjcf: sharpener.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 31, size: 512}
