# odil robot frames (issue 23): the TCP and wrist-camera frames printed for the robot and for a
# task at its bottleneck, and drawn with --picture; the picture never replaces a file silently.
source "$(dirname "$0")/lib.bash"

"$ODIL" robot frames > "$WORK/robot.txt" || fail "robot frames failed"
grep -q "x = closing axis" "$WORK/robot.txt" || fail "the closing axis is not named"
grep -q "pads slide along \[1, 0, 0\] of E" "$WORK/robot.txt" || fail "the closing axis is not E x"
grep -q "wrist camera 'wrist' (d405), X_EC: xyz \[0.000, -0.075, -0.060\] m, rpy_deg \[-12.0, 0.0, 0.0\]" \
  "$WORK/robot.txt" || fail "the wrist camera's X_EC is not the robot file's: $(grep X_EC "$WORK/robot.txt")"
grep -q "optical axis \[0.000, 0.208, 0.978\] (12.0 deg from the approach axis)" "$WORK/robot.txt" ||
  fail "the optical axis in E is not Rx(-12 deg) z"

PIC="$WORK/frames.png"
"$ODIL" robot frames --task insert_pencil --picture "$PIC" > "$WORK/task.txt" || fail "with a task"
grep -q "bottleneck in R, X_RB = X_RO X_OB: xyz \[0.370, -0.020, 0.150\] m, rpy_deg \[180.0, 0.0, -90.0\]" \
  "$WORK/task.txt" || fail "X_RB: $(grep X_RB "$WORK/task.txt")"
grep -q "approach (z) along \[0.000, 0.000, -1.000\] of R (-z), closing axis (x) along \[0.000, -1.000, 0.000\] (-y)" \
  "$WORK/task.txt" || fail "the bottleneck's axes: $(grep approach "$WORK/task.txt")"
grep -Eq "the wrist camera sees O's origin at pixel \([0-9]+, [0-9]+\) of its 848 x 480 image" "$WORK/task.txt" ||
  fail "where the wrist camera sees the object: $(grep sees "$WORK/task.txt")"
[ "$(head -c 8 "$PIC" | od -An -tx1 | tr -d ' ')" == 89504e470d0a1a0a ] || fail "--picture is not a PNG"
before=$(md5sum < "$PIC")
expect_fail "exists (use --force to replace it)" "$ODIL" robot frames --task insert_pencil --picture "$PIC"
[ "$(md5sum < "$PIC")" == "$before" ] || fail "the picture was replaced without --force"
"$ODIL" robot frames --task insert_pencil --picture "$PIC" --force > /dev/null || fail "--force"
expect_fail "exists and is not a file" "$ODIL" robot frames --picture "$WORK"
expect_fail "at most one of --task" "$ODIL" robot frames --task lift_rack --task-file x.yaml
expect_fail "unknown task" "$ODIL" robot frames --task no_such_task
echo ok
