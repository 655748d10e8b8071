# uncover_scissor (Stabilize-Act): the left arm holds a pair of scissors by the shank while the
# right arm pulls the cover off their blades. Format: docs/tasks.md.
name: uncover_scissor
description: >
  Closed scissors lie on a cutting mat, their blades in a weighted cover. The left gripper takes
  the scissors' shank and holds them; the right gripper takes the cover and pulls it 10 cm along
  the blades, off their tip, and lifts it 4 cm.
paradigm: stabilize-act
servo_arm: right
tolerance: >
  Grasp: the cover is 34 mm wide and the right gripper opens to 42 mm, 4 mm of play per pad; a
  TCP further off lands a pad on the cover's top. The finger tips pass 5 mm above the mat. The
  shank is 12 mm wide and the left gripper opens to 34 mm (11 mm of play per pad). Coordination:
  the cover's 0.25 kg rests on the blades on a rubber lining (friction 1.5), so pulling it takes
  up to 3.7 N, while the scissors slide on the mat at friction 0.2 under 0.33 kg (0.65 N): unless
  the left arm holds them, the scissors are dragged along with the cover. Success: the cover's
  centre at least 6 cm from the blades' tip (its back end 1.5 cm past the tip when it lies on
  the mat, more once lifted) and the scissors' pivot within 5 mm of where it lay on the mat and
  still on it, held 0.5 s.
scene:
  base: default
  # Blades towards -y (the right arm's side), shank and loops towards +y (the left's).
  objects:
    - {name: mat, file: objects/cutting_mat.yaml, pose: {xyz: [0.40, 0.06, 0.0], rpy: [0, 0, -1.5707963]}}
    - {name: scissors, file: objects/scissors.yaml, pose: {xyz: [0.40, 0.06, 0.003], rpy: [0, 0, -1.5707963]}}
    - {name: sleeve, file: objects/scissor_sleeve.yaml, pose: {xyz: [0.40, 0.0, 0.003], rpy: [0, 0, -1.5707963]},
       task_object: true}
task_object: sleeve
# Right TCP 14 cm above the cover, closing across it; the wrist camera, 7.5 cm towards the
# handles, sees the cover and the scissors (facing the tip instead, stage 3 did not converge). From 20 cm the 34 mm cover filled too little of the
# wrist image for stage 2 to become confident (odil run: "not visible at the global prior").
bottleneck: {pose: {xyz: [0.0, 0.0, 0.14], rpy_deg: [180, 0, 90]}}
script:
  - name: left_pregrasp
    # The right arm waits at the bottleneck with its wrist camera housing 7.5 cm towards the
    # handles, right above the shank: the left hand takes the shank's far end (x = -0.06, the
    # pads on x in [-0.07, -0.05]) leaning 20 deg about its closing axis, wrist away from the
    # right arm. Holding the shank's middle upright (x = -0.04, roll 180) put the left wrist
    # 7-21 mm inside that housing in the demo (MuJoCo lets robot geoms pass through each other;
    # the planner's collision model refused it); now the closest left-right pair over the demo
    # is 20 mm apart (left gripper base / right housing, during the right's grasp).
    left:  {primitive: stabilize, move: {object: scissors, pose: {xyz: [-0.06, 0.0, 0.065], rpy_deg: [200, 0, -90]}, speed: 0.1, linear: false},
            gripper: {opening: 0.034, force: 15}}
    right: {primitive: act}
  - name: left_grasp
    # Pad tips 9 mm above the mat (the lean lowers a pad's corner by 3 mm): above the finger
    # loops, on the shank's upper 12 mm.
    left:  {move: {object: scissors, pose: {xyz: [-0.06, 0.0, 0.034], rpy_deg: [200, 0, -90]}, speed: 0.03}}
  - name: left_close
    settle_s: 0.5
    left:  {gripper: {opening: 0.0, force: 15}}
  - name: right_pregrasp
    right: {move: {object: sleeve, pose: {xyz: [0.0, 0.0, 0.10], rpy_deg: [180, 0, 90]}, speed: 0.05},
            gripper: {opening: 0.042, force: 15}}
  - name: right_grasp
    # Pad tips 5 mm above the mat, on the cover's side walls and top block.
    right: {move: {object: sleeve, pose: {xyz: [0.0, 0.0, 0.030], rpy_deg: [180, 0, 90]}, speed: 0.02}}
  - name: right_close
    settle_s: 0.5
    right: {gripper: {opening: 0.0, force: 15}}
  - name: right_pull
    settle_s: 0.3
    # 10 cm along the blades (the cover's +x, R's -y at the demo pose): off the tip.
    right: {move: {object: sleeve, pose: {xyz: [0.10, 0.0, 0.030], rpy_deg: [180, 0, 90]}, speed: 0.03}}
  - name: right_lift
    settle_s: 0.3
    right: {move: {frame: relative, pose: {xyz: [0, 0, 0.04]}, speed: 0.03}}
randomization:
  objects: [sleeve, scissors, mat]
  yaw_deg: 60
  offset: [0.06, 0.06]
  # 6dof+ tilts the mat by up to 10 deg, not 30: the scissors slide on it by design (friction
  # 0.2, so that the left arm must hold them), which holds them only up to atan 0.2 = 11.3 deg.
  # Measured over seeds 1-10 (5 s at rest after the set-up): <= 0.4 mm at 10 deg; at 15 deg the
  # scissors and the cover slid 108 mm, at 30 deg off the mat.
  max_tilt_deg: 10
success:
  hold_s: 0.5
  all:
    # The cover off the blades: its centre 6 cm from the tip (x = 0.10 in the scissors' frame).
    - {apart: {a: {object: sleeve}, b: {object: scissors, point: [0.10, 0.0, 0.0]}, distance: 0.06}}
    # Not dragged: the pivot within 5 mm of where it lay on the mat (the mat's origin), on it.
    - {inside: {object: scissors, region: {object: mat, min: [-0.005, -0.005, 0.0], max: [0.005, 0.005, 0.008]}}}
