// golden: missing robot
task "missing_robot"
tool eraser { mass 0.15 kg; shape box (0.12, 0.05, 0.03) m }
frame board at (0.8, 0, 0.45) m
move linear to pose in board (0, 0, -0.05) m
