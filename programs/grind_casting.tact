// Grinding the curved top of a cast bracket from its CAD model: a raster laid onto the
// face, the disc's axis turning with the face's normal along every pass.
//
// The top is a cylinder of radius 150 mm about the part's y axis (`tactus mesh
// parts/casting.stl` draws it; tools/make_parts.py generates it). `wipe on` a frame on the
// face lays the pattern, planned in the frame's tangent plane, onto the mesh: each pass is
// the section of the part by a plane through the pass along the frame's z, and along it
// the task frame turns so that `force z` presses along the face's normal where the tool is
// (up to 11.5 deg from the crown's at the ends of the passes).

task "grind casting"

robot rpy6 from "robots/rpy6.urdf"

// A 40 mm grinding disc on a compliant pad, 80 mm from the flange.
tool grinder {
    mass 0.8 kg
    tcp (0, 0, 0.08) m
    shape cylinder radius 0.02 m length 0.01 m
    compliance stiffness 50000 N/m damping 400 Ns/m
}

// The fixture the casting stands on; the mesh's origin (the centre of its foot's bottom)
// and axes (z up) are the workpiece's frame.
frame fixture at (0.62, 0, 0.10) m

workpiece casting mesh "parts/casting.stl" units mm at fixture {
    friction 0.4
    deviation offset -1 mm along z        // the real casting stands 1 mm low
}

friction 0.4

// The face frames: on the crown and at the raster's first corner, where the disc lands
// along the normal there. A face frame's z points into the part and its x is the part's x
// laid into the face; `rpy (0, 0, 180) deg` turns both about z (x the part's -x, y its +y)
// to keep the wrist (joint 4) clear of its range.
frame crown at casting.face(near (0, 0, 50) mm) rpy (0, 0, 180) deg
frame corner at casting.face(near (30, -20, 50) mm) rpy (0, 0, 180) deg

ready = joints (0, 30, 95, 0, -40, 0) deg

move to ready speed 30 deg/s
move to pose in corner (0, 0, -0.03) m speed 30 deg/s
zero sensor

contact in corner {
    approach +z speed 0.01 m/s
    until force z >= 8 N within 6 s
}

// 60 x 40 mm from the corner, passes along the curved x, 5 mm stepover.
wipe on crown {
    force z 15 N
    path raster size (60, 40) mm pitch 5 mm
    speed 20 mm/s
    policy case1
    limit force 40 N, tilt 5 deg
    ramp 0.3 s
}

retreat 30 mm speed 0.05 m/s
move to ready speed 30 deg/s

expect rms force_error < 2 N, max tilt < 3 deg
