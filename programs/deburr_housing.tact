// Deburring a cast housing from its CAD model: three of its sharp top edges, picked by
// number and by a point near them (`tactus mesh parts/housing.stl` lists and draws them).
//
// `follow edge housing.edge(3) { … }` is the whole deburring pass on that edge: the tool
// moves to a stand-off on the edge's bisector (`lead in`, 30 mm by default), approaches
// along it until it touches, feeds along the edge pressing into it along the bisector
// (z of the edge's frame: 45° down for a square edge) from 5 mm past its start to 5 mm
// before its end (`trim`), and backs off along the bisector (`lead out`, 30 mm). A corner
// ends an edge (the mesh's edges are split where they turn by more than 60°), so each
// edge is one straight pass.

task "deburr housing"

robot rpy6 from "robots/rpy6.urdf"

tool file {
    mass 0.4 kg
    tcp (0, 0, 0.08) m
    shape cylinder radius 0.02 m length 0.01 m
}

// The fixture the housing stands on; the mesh's origin (the centre of its bottom face)
// and axes (z up) are the workpiece's frame.
frame fixture at (0.66, 0, 0.10) m

workpiece housing mesh "parts/housing.stl" units mm at fixture {
    friction 0.25
}

friction 0.25

ready = joints (0, 30, 95, 0, -40, 0) deg

move to ready speed 30 deg/s
zero sensor

// The top edge facing the robot (x = -60 mm).
follow edge housing.edge(3) {
    force z 15 N
    speed 20 mm/s
    policy case1
    limit force 40 N
    ramp 0.3 s
}
move to ready speed 30 deg/s

// The chamfer's lower edge (y = +40 mm, z = 36 mm), picked by a point near it.
follow edge housing.edge(near (0, 40, 36) mm) {
    force z 15 N
    speed 20 mm/s
    policy case1
    limit force 40 N
    ramp 0.3 s
}
move to ready speed 30 deg/s

// The chamfer's upper edge (y = +36 mm), between the top and the chamfer: its bisector
// leans 22.5° from vertical.
follow edge housing.edge(5) {
    force z 15 N
    speed 20 mm/s
    policy case1
    limit force 40 N
    ramp 0.3 s
}
move to ready speed 30 deg/s

expect rms force_error < 2 N
