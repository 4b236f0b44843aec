// golden: a unit on one component of a vector
task "unit_inside_vector"
robot rpy6 from "../../../programs/robots/rpy6.urdf"
tool eraser { mass 0.15 kg; tcp (0, 0, 45 mm) m; shape box (0.12, 0.05, 0.03) m }
