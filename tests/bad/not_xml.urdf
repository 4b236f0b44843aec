<!-- expect: E040: cannot read the URDF -->
this is not a robot description
