// golden: an edge point the arm cannot reach, in the middle of the edge
task "edge_point_out_of_reach"
robot rpy6 from "../../../programs/robots/rpy6.urdf"
tool file { mass 0.3 kg; tcp (0, 0, 0.1) m; shape cylinder radius 0.01 m length 0.1 m }
start joints (0, 40, 85, 0, -35, 0) deg
frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg
above = pose in board (0, -0.3, -0.05) m
move linear to above speed 0.25 m/s
contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }
follow edge in board {
    edge through (0, -0.3, 0) m, (0, -0.2, 0) m, (0.2, 1.4, 0) m, (0, -0.1, 0) m
    force z 15 N
    speed 20 mm/s
}
