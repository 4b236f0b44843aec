// Grinding a plate: a disc grinder rasters over a horizontal plate with constant force.
//
// The plate lies on a table in front of the robot. The disc presses down with 20 N while
// the TCP rasters back and forth over a 200 x 150 mm patch.

task "grind plate"

robot rpy6 from "robots/rpy6.urdf"

// A 100 mm grinding disc, 20 mm thick, mounted 60 mm from the flange.
tool grinder {
    mass 1.2 kg
    tcp (0, 0, 0.06) m
    shape cylinder radius 0.05 m length 0.02 m
    compliance stiffness 50000 N/m damping 400 Ns/m     // the abrasive pad
}

// The table top, and the plate's frame on it: rpy (180, 0, 0) turns z to point down into
// the plate, so `force z` presses and the raster runs in x and y.
frame table at (0.60, 0, 0.12) m
frame plate at (0, 0, 0.01) m rpy (180, 0, 0) deg in table

workpiece steel plate (0.30, 0.25) m thickness 0.01 m at plate {
    friction 0.45
}

friction 0.45

ready = joints (0, 35, 95, 0, 50, 0) deg
corner = pose in plate (-0.10, -0.075, -0.03) m

move to ready speed 40 deg/s
move linear to corner speed 0.2 m/s
zero sensor

contact in plate {
    approach +z speed 0.01 m/s
    until force z >= 15 N or distance >= 40 mm within 6 s
}

wipe in plate {
    force z 20 N
    moment x 0 Nm, y 0 Nm            // the disc follows the plate's slope
    path raster size (0.20, 0.15) m pitch 30 mm
    speed 0.05 m/s
    policy case1
    limit force 60 N, tilt 8 deg
    ramp 0.5 s
    on contact_lost abort
}

retreat 30 mm speed 0.05 m/s
move to ready speed 40 deg/s

expect rms force_error < 3 N
