// Polishing a domed cover from its STL (written from docs/meshes.md): a spiral on the
// dome's top, the pad turning with the face's normal.
task "polish dome"
robot rpy6 from "../../programs/robots/rpy6.urdf"

tool pad {
    mass 0.5 kg
    tcp (0, 0, 0.07) m
    shape cylinder radius 0.015 m length 0.01 m
}

frame table at (0.60, 0.05, 0.10) m
workpiece cover mesh "parts/dome.stl" units mm at table {
    friction 0.3
}
friction 0.3

frame top at cover.face(near (0, 0, 50) mm)

ready = joints (0, 30, 95, 0, -40, 0) deg
move to ready speed 30 deg/s
move to pose in top (0, 0, -0.02) m speed 30 deg/s
zero sensor
contact in top {
    approach +z speed 0.01 m/s
    until force z >= 5 N within 5 s
}
wipe on top {
    force z 10 N
    path spiral radius 30 mm pitch 6 mm
    speed 15 mm/s
    limit tilt 5 deg
}
retreat 20 mm
move to ready speed 30 deg/s
expect rms force_error < 2 N, max tilt < 3 deg
