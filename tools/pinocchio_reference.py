"""Reference kinematics and dynamics from Pinocchio, an independent rigid-body library.

Writes tests/fixtures/pinocchio_reference.json, which tests/it/robot.rs compares with Tactus
(pose to 1e-9, Jacobian, mass matrix and gravity to 1e-8). Re-run after changing a URDF:

    pip install pin
    python3 tools/pinocchio_reference.py
"""
import json, math, os
import numpy as np
import pinocchio as pin

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ARMS = [("programs/robots/rpy6.urdf", "tool0"), ("tests/fixtures/ur5_robot.urdf", "tool0")]
CONFIGS = [
    [0, 0, 0, 0, 0, 0],
    [0.3, -0.7, 1.1, -0.4, 0.9, 0.2],
    [-1.2, 0.5, -0.8, 2.0, -1.3, 2.5],
    [0.0, 0.6981317007977318, 1.4835298641951802, 0.0, -0.6108652381980153, 0.0],
]

out = []
for path, tip in ARMS:
    model = pin.buildModelFromUrdf(os.path.join(ROOT, path))
    data = model.createData()
    fid = model.getFrameId(tip)
    for q in CONFIGS:
        q = np.array(q, dtype=float)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        oMf = data.oMf[fid]
        quat = pin.Quaternion(oMf.rotation).coeffs()  # x, y, z, w
        if quat[3] < 0:
            quat = -quat
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        g = pin.computeGeneralizedGravity(model, data, q)
        out.append({
            "urdf": path, "tip": tip, "q": q.tolist(),
            "position": oMf.translation.tolist(), "quaternion": quat.tolist(),
            "jacobian": J.tolist(), "mass_matrix": M.tolist(), "gravity": g.tolist(),
        })
with open(os.path.join(ROOT, "tests/fixtures/pinocchio_reference.json"), "w") as f:
    json.dump({"library": f"pinocchio {pin.__version__}", "cases": out}, f, indent=1)
print(f"wrote {len(out)} cases with pinocchio {pin.__version__}")
