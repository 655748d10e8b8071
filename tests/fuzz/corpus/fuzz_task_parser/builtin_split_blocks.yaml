# split_blocks (Rearrange-Act): the right arm picks up two interlocked blocks and holds them at
# the demonstrated pose; the left arm takes one block and pulls it off the other's peg.
# Format: docs/tasks.md.
name: split_blocks
description: >
  Two blocks lie on the table joined by a 14 mm square peg in a blind hole. The right gripper
  takes the peg block (block_a), lifts the pair and holds it 12 cm up at the demonstrated pose;
  the left gripper then takes the other block (block_b) and pulls it 5 cm straight off the peg.
paradigm: rearrange-act
servo_arm: right
tolerance: >
  Interlock: the 14 mm peg sits 24 mm deep in a 15.5 mm hole, 0.75 mm of play per side, so
  the blocks separate only by a pull along the peg's axis; 3.6 deg of misalignment binds it.
  Grasp: block_b is 36 mm wide and the left gripper opens to 42 mm, 3 mm of play per pad, and
  it hangs in the air on the peg, so nothing pushes it into the grasp: measured, a left grasp
  4 mm across the pads still succeeds and 5 mm lands a pad on the block's top (the pair twists
  in the right gripper and block_b drops), i.e. the pair must come back to within ~4 mm (about
  3 deg of yaw at 7 cm from the right's grasp) of where the demo held it. Coordination: the left arm's grasp and pull are replayed in
  joint space, so they only meet the block if the right arm's rearrange brought the pair back to
  the demonstrated pose, and the pull only separates the blocks while the right arm holds
  block_a still against it. Success: the blocks' origins at least 9.5 cm apart (6.5 cm when
  joined, the peg leaves the hole at 8.9 cm) and both still at least 10 cm above the table (held
  by the grippers, not dropped), held 0.5 s.
scene:
  base: default
  objects:
    - {name: block_a, file: objects/split_block_a.yaml, pose: {xyz: [0.42, -0.08, 0.0]}, task_object: true}
    - {name: block_b, file: objects/split_block_b.yaml, pose: {xyz: [0.42, -0.015, 0.0]}}
task_object: block_a
# Right TCP 15 cm above the pair's middle; the wrist camera, 7.5 cm towards -y and 6 cm higher,
# sees both printed tops.
bottleneck: {pose: {xyz: [0.0, 0.03, 0.15], rpy_deg: [180, 0, 180]}}
script:
  - name: right_pregrasp
    right: {primitive: rearrange, move: {object: block_a, pose: {xyz: [0.0, 0.0, 0.10], rpy_deg: [180, 0, 180]}, speed: 0.05},
            gripper: {opening: 0.05, force: 15}}
  - name: right_grasp
    # Pad tips 4 mm above the table, across block_a's 40 mm (5 mm of play per pad).
    right: {move: {object: block_a, pose: {xyz: [0.0, 0.0, 0.029], rpy_deg: [180, 0, 180]}, speed: 0.03}}
  - name: right_close
    settle_s: 0.5
    right: {gripper: {opening: 0.0, force: 15}}
  - name: right_lift
    right: {move: {frame: relative, pose: {xyz: [0, 0, 0.10]}, speed: 0.05}}
  - name: right_place
    # The demonstrated pose, in R: block_a's bottom 12 cm up at (0.40, -0.07).
    settle_s: 0.5
    right: {move: {frame: robot, pose: {xyz: [0.40, -0.07, 0.149], rpy_deg: [180, 0, 180]}, speed: 0.05}}
  - name: left_pregrasp
    right: {primitive: none}
    left:  {primitive: act, move: {frame: object_now, object: block_b, pose: {xyz: [0.0, 0.013, 0.09], rpy_deg: [180, 0, 180]}, speed: 0.1},
            gripper: {opening: 0.042, force: 15}}
  - name: left_grasp
    # The pads on block_b's solid back half, centred on its height.
    left:  {move: {frame: object_now, object: block_b, pose: {xyz: [0.0, 0.013, 0.018], rpy_deg: [180, 0, 180]}, speed: 0.03}}
  - name: left_close
    settle_s: 0.5
    left:  {gripper: {opening: 0.0, force: 15}}
  - name: left_pull
    settle_s: 0.3
    # 5 cm along the peg's axis (R's +y at the demonstrated pose): the peg leaves the hole at 2.4.
    left:  {move: {frame: relative, pose: {xyz: [0, 0.05, 0]}, speed: 0.02}}
randomization:
  objects: [block_a, block_b]
  yaw_deg: 60
  offset: [0.06, 0.06]
success:
  hold_s: 0.5
  all:
    - {apart: {a: {object: block_a}, b: {object: block_b}, distance: 0.095}}
    - {above: {object: block_a, height: 0.10}}
    - {above: {object: block_b, height: 0.10}}
