// Deburring a cast bracket's rim from its STL (written from docs/meshes.md §3): the rim's
// straight end edge where the curved top meets the end face, and the foot's front edge.
task "deburr casting rim"
robot rpy6 from "../../programs/robots/rpy6.urdf"

tool burr {
    mass 0.5 kg
    tcp (0, 0, 0.09) m
    shape cylinder radius 0.012 m length 0.02 m
}

frame fixture at (0.62, 0, 0.10) m
workpiece casting mesh "../../programs/parts/casting.stl" units mm at fixture {
    friction 0.35
    deviation offset -1 mm along z
}
friction 0.35

ready = joints (0, 30, 95, 0, -40, 0) deg
move to ready speed 30 deg/s
zero sensor

// Edge 3: x = -50 mm, z = 40 mm, 80 mm long, 71° between the curved top and the end face.
follow edge casting.edge(3) {
    force z 12 N
    speed 15 mm/s
    limit force 40 N
}
move to ready speed 30 deg/s

// The foot's top front edge (x = -65 mm, z = 10 mm), picked near its middle.
follow edge casting.edge(near (-65, 0, 10) mm) {
    force z 12 N
    speed 15 mm/s
    lead in 20 mm
    trim 10 mm
    limit force 40 N
}
move to ready speed 30 deg/s

expect rms force_error < 2 N
