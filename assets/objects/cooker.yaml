# A rice cooker (place_in_cooker): a printed 110 mm body with a 30 mm square well (3 mm
# clearance per side around the 24 mm block). 1.5 kg, so that neither arm moves it by contact.
name: cooker
mjcf: cooker.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 51, size: 1024}
