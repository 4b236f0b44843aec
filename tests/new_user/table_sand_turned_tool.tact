// Written from the README: a sanding disc on a table top, the approach pose turned 180°
// about the tool axis as E048 suggested for joint 4. The wipe has no `orientation`, so it
// would turn the disc back in contact: E075 (on old main it checked clean and stopped with
// "the target is out of reach").
task "sand a table top"
robot rpy6 from "../../programs/robots/rpy6.urdf"
tool sander {
    mass 0.8 kg
    tcp (0, 0, 0.08) m
    shape cylinder radius 0.04 m length 0.02 m
}
frame table at (0.55, 0.15, 0.20) m rpy (180, 0, 0) deg
workpiece top box (0.4, 0.3, 0.03) m at table { friction 0.5 }
friction 0.5
home = joints (0, 40, 85, 0, -35, 0) deg
above = pose in table (-0.08, -0.05, -0.04) m rpy (0, 0, 180) deg
move to home speed 30 deg/s
move to above speed 30 deg/s
zero sensor
contact in table {
    approach +z speed 0.01 m/s
    until force z >= 5 N within 8 s
}
wipe in table {
    force z 15 N
    moment x 0 Nm, y 0 Nm
    path raster size (0.16, 0.10) m pitch 0.03 m
    speed 0.1 m/s
    limit force 40 N, tilt 5 deg
    ramp 0.3 s
    settle 0.3 s
}
retreat 0.05 m speed 0.1 m/s
move to home speed 30 deg/s
expect rms force_error < 2 N
