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
<!-- Body contents of a rack instance; ${name} is the instance name. Frame at the centre of the
     bottom face; the long axis is y, with a vertical handle fin at each end (y = +-0.16).
     A fin is 12 mm thick (along y) and 60 mm tall, so a 2 x 25 mm gripper closes on it with
     up to 19 mm of play per side; it stands on a bridge outside the tray so that the finger
     pads clear the tray's end walls by 1 cm when the TCP is 5 cm above the table. -->
<geom name="${name}/tray" type="box" size="0.07 0.13 0.004" pos="0 0 0.004" material="${name}/print"
      mass="0.72" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/rail_a" type="box" size="0.004 0.13 0.009" pos="0.066 0 0.013" material="${name}/frame"
      mass="0.03" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/rail_b" type="box" size="0.004 0.13 0.009" pos="-0.066 0 0.013" material="${name}/frame"
      mass="0.03" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/bar_a" type="box" size="0.062 0.004 0.004" pos="0 0.06 0.018" material="${name}/frame"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/bar_b" type="box" size="0.062 0.004 0.004" pos="0 -0.06 0.018" material="${name}/frame"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/end_a" type="box" size="0.07 0.004 0.011" pos="0 0.126 0.015" material="${name}/frame"
      mass="0.02" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/end_b" type="box" size="0.07 0.004 0.011" pos="0 -0.126 0.015" material="${name}/frame"
      mass="0.02" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/bridge_a" type="box" size="0.035 0.017 0.004" pos="0 0.147 0.011" material="${name}/frame"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/bridge_b" type="box" size="0.035 0.017 0.004" pos="0 -0.147 0.011" material="${name}/frame"
      mass="0.01" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/handle_a" type="box" size="0.035 0.006 0.03" pos="0 0.16 0.045" material="${name}/handle"
      mass="0.02" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
<geom name="${name}/handle_b" type="box" size="0.035 0.006 0.03" pos="0 -0.16 0.045" material="${name}/handle"
      mass="0.02" friction="1.0 0.01 0.001" contype="2" conaffinity="3"/>
