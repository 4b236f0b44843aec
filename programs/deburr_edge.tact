// Deburring an edge: a flat file presses onto the top edge of a block and feeds along it.
//
// The file's face touches the edge along a line. The normal force pushes at 45 degrees
// into the edge; the feed runs along the edge at constant speed.

task "deburr edge"

robot rpy6 from "robots/rpy6.urdf"

tool file {
    mass 0.4 kg
    tcp (0, 0, 0.08) m
    shape cylinder radius 0.02 m length 0.01 m
}

// The block's top face, z pointing down into it...
frame part at (0.72, 0, 0.20) m rpy (180, 0, 0) deg
// ...and a frame on its near top edge, tipped 45 deg so that z points into the edge.
// Frames may be given relative to other frames.
frame edge at (-0.05, 0, 0) m rpy (0, 45, 0) deg in part

workpiece block box (0.10, 0.30, 0.10) m at part {
    friction 0.25
}

friction 0.25

// Wrist bent down (joint 5 negative): with +40° the path to `above` turns joint 4
// through its −180° limit, which is a protective stop.
ready = joints (0, 30, 95, 0, -40, 0) deg
above = pose in edge (0, -0.10, -0.03) m

move to ready speed 30 deg/s
move linear to above speed 0.1 m/s
zero sensor

contact in edge {
    approach +z speed 0.01 m/s
    until force z >= 10 N within 5 s
}

// Line contact: normal force into the edge, feed along the edge (the frame's y).
follow edge in edge {
    edge from (0, -0.10, 0) m to (0, 0.10, 0) m
    force z 15 N
    speed 20 mm/s
    policy case1
    limit force 40 N
    ramp 0.3 s
}

retreat 30 mm
move to ready speed 30 deg/s

expect rms force_error < 2 N
