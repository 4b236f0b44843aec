// golden: missing tool
task "missing_tool"
robot rpy6 from "../../../programs/robots/rpy6.urdf"
home = joints (0, 0, 0, 0, 0, 0) deg
move to home
