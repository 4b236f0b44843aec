// golden: declarations that do not parse are reported once, their uses stay silent
task "declaration_did_not_parse"
robot rpy6 from "../../../programs/robots/rpy6.urdf"
tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m }
start joints (0, 40, 85, 0, -35, 0) deg
frame board at (0.80, 0, 450 mm) m rpy (0, 90, 0) deg
home = joints (0, 40, 85, 0, -35 deg, 0) deg
above = pose in board (0, -0.3, -0.05) m
move to home
move linear to above speed 0.25 m/s
contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }
