# The default scene: the robot at a wooden table, one textured box as the task object and a
# mug beside it. Poses are in the robot base frame R (x forward, z up, table top at z = 0).
name: default
description: Textured box (task object) and a mug on a wooden table.
table:
  size: [0.8, 1.2]
  center: [0.45, 0.0]
  material: {cube: false, pattern: wood, seed: 3, rgb: [0.62, 0.46, 0.32], size: 512, texrepeat: [2, 2]}
background: {cube: false, pattern: uniform, seed: 1, rgb: [0.78, 0.79, 0.8], size: 64}
lights:
  - {pos: [0.5, 0.3, 1.6], dir: [0, -0.2, -1], diffuse: [0.55, 0.55, 0.55], ambient: [0.15, 0.15, 0.15]}
  - {pos: [0.9, -0.6, 1.2], dir: [-0.4, 0.5, -1], diffuse: [0.3, 0.3, 0.3]}
global_camera:
  model: d415
  # On a post at the far side of the table, looking back and down at the workspace.
  pose: {look_at: {eye: [1.1, -0.3, 0.7], target: [0.4, 0.0, 0.08]}}
objects:
  - {name: box, file: objects/tray.yaml, pose: {xyz: [0.42, -0.15, 0.0], rpy: [0, 0, 0.4]}, task_object: true}
  - {name: mug, file: objects/mug.yaml, pose: {xyz: [0.5, 0.12, 0.0], rpy: [0, 0, 0]}}
#@file objects/tray.yaml
# The example's object: the built-in rack's geometry (its MJCF fragment, referenced by a path
# relative to this file) with a print of its own. A fragment can be any MJCF body content;
# docs/scenes.md lists the conventions (${name} placeholders, contype/conaffinity).
name: tray
mjcf: tray.xml
free: true
materials:
  - {name: print, cube: true, pattern: label, seed: 121, size: 1024}
  - {name: frame, cube: true, pattern: speckle, seed: 122, rgb: [0.35, 0.4, 0.5], size: 128}
  - {name: handle, cube: true, pattern: uniform, seed: 123, rgb: [0.2, 0.6, 0.3], size: 64}
#@file objects/tray.xml
<geom name="${name}/g" type="box" size="0.05 0.05 0.05"/>
</body><body name="evil">
