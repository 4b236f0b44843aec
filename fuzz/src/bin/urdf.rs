//! Fuzz target: URDF bytes → the robot model Tactus builds from them (XML limits, link tree,
//! joints, limits, inertias). A panic or a model with non-finite numbers is a finding.

fn main() {
    afl::fuzz!(|data: &[u8]| {
        let Ok(text) = std::str::from_utf8(data) else { return };
        if let Ok(model) = tactus::robot::RobotModel::from_urdf_str(text, None) {
            assert!(model.dof() > 0);
            for j in &model.joints {
                assert!(j.body.mass.is_finite() && j.velocity.is_finite() && j.effort.is_finite());
            }
            let q = vec![0.0; model.dof()];
            let f = model.frames(&q);
            let _ = model.crba(&f);
        }
    });
}
