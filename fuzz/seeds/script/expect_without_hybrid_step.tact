// An expectation on a metric only a hybrid step measures, in a script without one.
task "expect_without_hybrid_step"
robot rpy6 from "../../../programs/robots/rpy6.urdf"
tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m }
home = joints (0, 40, 85, 0, -35, 0) deg
move to home speed 30 deg/s
expect max tilt < 1 deg, max duration < 30 s
