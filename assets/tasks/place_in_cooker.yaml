# place_in_cooker (Act-Act): the left arm lifts the cooker's lid by its knob and holds it up and
# aside; the right arm, holding a 24 mm block from the start, lowers it into the cooker's 30 mm
# well and lets go. Format: docs/tasks.md.
name: place_in_cooker
description: >
  A rice cooker with its lid on stands on the table. The left gripper takes the lid's knob,
  lifts the lid 14 cm and holds it aside; the right gripper, which holds a 24 mm cube, lowers
  it 7 mm into the cooker's 30 mm square well, opens and withdraws.
paradigm: act-act
servo_arm: right
tolerance: >
  Clearance: the well is 30 mm square and the block 24 mm, 3 mm per side, with no chamfer; the
  block is released 7 mm deep with the finger tips 4 mm above the cooker's top, so a placement
  more than about 3 mm off lands the block's edge on the rim. The knob is 12 mm thick and the
  left gripper opens to 34 mm (11 mm of play per pad). Coordination: the lid covers the well,
  so the right arm can only place the block after the left arm has lifted the lid, and the
  left must keep holding it up and clear of the right gripper's path while the right places.
  Success: the block's centre inside the well (within 4 mm of its axis, at most 35 mm above
  the cooker's bottom, i.e. resting on the well's floor at 15 mm, its top below the rim) and the
  lid's bottom at least 12 cm above the table (it lay at 6 cm), held 0.5 s.
scene:
  base: default
  objects:
    - {name: cooker, file: objects/cooker.yaml, pose: {xyz: [0.42, 0.0, 0.0]}, task_object: true}
    - {name: lid, file: objects/cooker_lid.yaml, pose: {xyz: [0.42, 0.0, 0.06]}}
    - {name: block, file: objects/food_block.yaml, pose: {xyz: [0.2, -0.4, 0.05]}}   # replaced by the initial grasp
task_object: cooker
# Right TCP 22 cm above the cooker, 10 cm towards -y, clear of the left arm's way down to the
# knob; the wrist camera, 7.5 cm further out, sees the whole printed top. With the arms solid to
# each other (docs/reality-gap.md) the earlier 6 cm / 20 cm let the left elbow hit the waiting
# right arm once the cooker turned: odil run seeds 2000-2002 (4dof), 0 of 3 at 6 cm, 2 of 3 at
# 10 cm, 1 of 2 at 12 cm / 24 cm (the rest collisions between the arms' upper links).
bottleneck: {pose: {xyz: [0.0, -0.10, 0.22], rpy_deg: [180, 0, -90]}}
initial_grasps:
  # The block's centre on the approach axis 24 mm below the TCP: its top 12 mm below the pad
  # centres, 11 mm of it below the finger tips.
  - {arm: right, object: block, pose: {xyz: [0, 0, 0.024]}, opening: 0.024, force: 15}
script:
  - name: left_pregrasp
    left:  {primitive: act, move: {object: cooker, pose: {xyz: [0.0, 0.0, 0.16], rpy_deg: [180, 0, 180]}, speed: 0.1},
            gripper: {opening: 0.034, force: 15}}
    right: {primitive: act}
  - name: left_grasp
    # Pad tips 3 mm above the lid's plate (knob from 6 to 28 mm above the lid's bottom).
    left:  {move: {object: cooker, pose: {xyz: [0.0, 0.0, 0.094], rpy_deg: [180, 0, 180]}, speed: 0.03}}
  - name: left_close
    settle_s: 0.5
    left:  {gripper: {opening: 0.0, force: 15}}
  - name: left_lift
    # Up and away from the right arm at once: lifted straight up, the left wrist met the right
    # one (the demonstration's arms collided at t = 11.6 s).
    left:  {move: {frame: relative, pose: {xyz: [0, 0.05, 0.14]}, speed: 0.05}}
  - name: left_aside
    left:  {move: {frame: relative, pose: {xyz: [0, 0.05, 0.0]}, speed: 0.05}}
  - name: right_above_well
    right: {move: {object: cooker, pose: {xyz: [0.0, 0.0, 0.13], rpy_deg: [180, 0, -90]}, speed: 0.05}}
  - name: right_lower
    settle_s: 0.3
    # The block's bottom 7 mm below the rim (z = 0.06): TCP = 0.053 + 0.036. The teacher
    # centres the block, not the TCP: by now the block has swung about 3 deg about the closing
    # axis in the grasp (the pads hold only its top 13 mm), 1.5 mm towards the cooker's -x
    # (measured), so the TCP aims 1.5 mm the other way.
    right: {move: {object: cooker, pose: {xyz: [0.0015, 0.0, 0.089], rpy_deg: [180, 0, -90]}, speed: 0.01}}
  - name: right_release
    settle_s: 0.5
    right: {gripper: {opening: 0.034, force: 15}}
  - name: right_retreat
    settle_s: 0.3
    right: {move: {frame: relative, pose: {xyz: [0, 0, 0.06]}, speed: 0.03}}
randomization:
  objects: [cooker, lid]
  yaw_deg: 60
  offset: [0.06, 0.06]
success:
  hold_s: 0.5
  all:
    # The block's centre in the well (30 mm square, floor at z = 0.015, rim at 0.06): lying on
    # the floor its centre is at 0.027; 0.035 allows a slight tilt but not a block on the rim.
    - {inside: {object: block, region: {object: cooker, min: [-0.004, -0.004, 0.015], max: [0.004, 0.004, 0.035]}}}
    # The lid held up (its bottom lay at 0.06).
    - {above: {object: lid, height: 0.12}}
