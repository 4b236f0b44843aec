// expect: E024 at 4:1: motion command before the `tool` is declared
task "bad"
robot rpy6 from "../../programs/robots/rpy6.urdf"
move to joints (0, 40, 85, 0, -35, 0) deg
tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m }
start joints (0, 40, 85, 0, -35, 0) deg
frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg
s0 = pose in board (0, -0.3, -0.05) m
