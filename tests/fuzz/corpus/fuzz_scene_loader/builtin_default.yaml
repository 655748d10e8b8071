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
  - {name: box, file: objects/textured_box.yaml, pose: {xyz: [0.42, -0.15, 0.0], rpy: [0, 0, 0.4]}, task_object: true}
  - {name: mug, file: objects/mug.yaml, pose: {xyz: [0.5, 0.12, 0.0], rpy: [0, 0, 0]}}
