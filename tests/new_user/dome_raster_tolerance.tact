// Sanding the domed cover with a raster, written from docs/meshes.md (§1 workpiece clauses,
// §4 a path on a face): the pad follows the cap's normal; the collision mesh may lie 20 µm
// from the STL (`collision tolerance`, §6).
task "sand dome raster"
robot rpy6 from "../../programs/robots/rpy6.urdf"

tool pad {
    mass 0.5 kg
    tcp (0, 0, 0.07) m
    shape cylinder radius 0.012 m length 0.01 m
}

frame table at (0.60, 0.05, 0.10) m
workpiece cover mesh "parts/dome.stl" units mm at table {
    friction 0.3
    collision tolerance 20 um
}
friction 0.3

frame crown at cover.face(near (0, 0, 50) mm) rpy (0, 0, 180) deg
frame start at cover.face(near (15, -10, 50) mm) rpy (0, 0, 180) deg

ready = joints (0, 30, 95, 0, -40, 0) deg
move to ready speed 30 deg/s
move to pose in start (0, 0, -0.02) m speed 30 deg/s
zero sensor
contact in start {
    approach +z speed 0.01 m/s
    until force z >= 5 N within 5 s
}
wipe on crown {
    force z 10 N
    path raster size (30, 20) mm pitch 5 mm
    speed 15 mm/s
    limit tilt 5 deg
}
retreat 20 mm
move to ready speed 30 deg/s
expect rms force_error < 2 N, max tilt < 3 deg
