# A tray rack with a vertical handle fin at each end (lift_rack). 0.9 kg in all (0.45 kg per
# arm, YuMi's payload): the 1.4 N m it hangs on one handle is twice what one gripper's pads can
# hold level, so a level lift needs both arms together.
name: rack
mjcf: rack.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 21, size: 1024}
  - {name: frame, cube: true, pattern: speckle, seed: 22, rgb: [0.55, 0.57, 0.6], size: 128}
  - {name: handle, cube: true, pattern: uniform, seed: 23, rgb: [0.8, 0.25, 0.2], size: 64}
