// Deburring the housing's long top edge and its front corner edge (written from the
// README and docs/meshes.md): the real part stands 1 mm low, the tool is compliant.
task "deburr housing long edge"
robot rpy6 from "../../programs/robots/rpy6.urdf"

tool file {
    mass 0.4 kg
    tcp (0, 0, 0.08) m
    shape cylinder radius 0.02 m length 0.01 m
    compliance stiffness 50000 N/m damping 400 Ns/m
}

frame fixture at (0.66, 0, 0.10) m
workpiece housing mesh "../../programs/parts/housing.stl" units mm at fixture {
    friction 0.25
    deviation offset -1 mm along z
}
friction 0.25

ready = joints (0, 30, 95, 0, -40, 0) deg
move to ready speed 30 deg/s
zero sensor

// Edge 1: y = -40 mm along the top, 120 mm, with the tool leaned 10° about the edge.
follow edge housing.edge(1) rpy (10, 0, 0) deg {
    force z 10 N
    speed 25 mm/s
    limit force 40 N
}
move to ready speed 30 deg/s

// The vertical edge at the front left corner (x = -60, y = -40), bottom to top.
follow edge housing.edge(near (-60, -40, 20) mm) {
    force z 10 N
    speed 15 mm/s
    limit force 40 N
}
move to ready speed 30 deg/s
expect rms force_error < 2 N
