// golden: numbers and units written the way another language would
task "number_spellings"
robot rpy6 from "../../../programs/robots/rpy6.urdf"
tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m }
start joints (0, 40, 85, 0, -35, 0) deg
wait 0x10 s
wait 1e s
wait 2 sec
move joint to start speed 30 degrees/sec
home = joints (0, 40, 85, 0, -35, 0) deg
move to home speed 30 degrees/sec
