"""Pinocchio's M(q), bias C(q, qd) qd + g(q) and g(q) for the URDF arms armsweep
ships, at fixed pseudo-random states: the reference values tests/urdf.rs holds
armsweep's URDF reader and dynamics to (docs/model.md, "URDF arms").

    bash benches/pinocchio/urdf_reference.sh     # writes tests/data/pinocchio_urdf.json

Joints other than the chain's revolute ones (the Panda's prismatic fingers) are
locked at 0 with pin.buildReducedModel, as armsweep locks them.
"""
import json
import sys

import numpy as np
import pinocchio as pin

ARMS = [
    # (name, URDF path from the repository root, joints locked at 0)
    ("panda", "robots/panda/panda.urdf", ["panda_finger_joint1", "panda_finger_joint2"]),
    ("ur5", "robots/ur5/ur5.urdf", []),
]
STATES = 4


def main(root, out):
    rng = np.random.default_rng(20261216)
    result = {"pinocchio": pin.__version__, "arms": []}
    for name, path, locked in ARMS:
        full = pin.buildModelFromUrdf(f"{root}/{path}")
        ids = [full.getJointId(j) for j in locked]
        model = pin.buildReducedModel(full, ids, pin.neutral(full)) if ids else full
        assert model.nq == model.nv, "revolute joints only (continuous ones take cos, sin)"
        data = model.createData()
        states = []
        for _ in range(STATES):
            lo = np.maximum(model.lowerPositionLimit, -np.pi)
            hi = np.minimum(model.upperPositionLimit, np.pi)
            q = rng.uniform(lo, hi)
            qd = rng.uniform(-2.0, 2.0, model.nv)
            m = pin.crba(model, data, q)
            m = np.triu(m) + np.triu(m, 1).T
            bias = pin.rnea(model, data, q, qd, np.zeros(model.nv))
            g = pin.computeGeneralizedGravity(model, data, q)
            states.append({
                "q": q.tolist(),
                "qd": qd.tolist(),
                "mass": m.flatten().tolist(),
                "bias": bias.tolist(),
                "gravity": g.tolist(),
            })
        result["arms"].append({
            "name": name,
            "urdf": path,
            "joints": [model.names[i] for i in range(1, model.njoints)],
            "states": states,
        })
    with open(out, "w") as f:
        json.dump(result, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
