# A small wooden crate (low-contrast grain: little for a feature matcher) with a printed sticker
# on its top, the only strongly textured patch.
name: bench_wood_crate
mjcf: bench_wood_crate.xml
free: true
materials:
  - {name: wood, cube: true, pattern: wood, seed: 111, size: 512, rgb: [0.7, 0.55, 0.35]}
  - {name: sticker, cube: true, pattern: label, seed: 112, size: 512}
