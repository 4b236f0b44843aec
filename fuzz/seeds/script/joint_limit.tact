// golden: joint limit
task "joint_limit"
robot rpy6 from "../../../programs/robots/rpy6.urdf"
tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m }
frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg
start = pose in board (0, -0.3, -0.05) m
home = joints (0, 40, 175, 0, -35, 0) deg
