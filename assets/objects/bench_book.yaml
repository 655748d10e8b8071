# A flat book: a large printed cover, thin sides.
name: bench_book
mjcf: bench_book.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 31, size: 1024}
