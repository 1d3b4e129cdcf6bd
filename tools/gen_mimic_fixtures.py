#!/usr/bin/env python3
"""Pinocchio's reference for mimic joints on an arm chain (tests/tests/mimic.rs): the example
robots whose URDF chains hold mimic joints (examples/robots/telescope_lift.urdf: three
prismatic segments following a fourth; examples/robots/mecanum_gripper_7dof.urdf: an inner
finger following its knuckle by -1), built with Pinocchio's mimic support, the joints off the
chain locked at zero. At a few configurations of the chain's coordinates: the tip link's
placement in the base link's frame, its Jacobian (LOCAL_WORLD_ALIGNED: linear velocity of the
tip's origin, then angular velocity), the joint-space inertia (CRBA) and the gravity torques
(gravity along -z of the base link). Not needed by `cargo test`: the output is committed.

    pip install pin
    python3 tools/gen_mimic_fixtures.py
"""
import json
import pathlib

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parent.parent
CASES = [
    ("telescope_lift", "link_grasp_center"),
    ("mecanum_gripper_7dof", "left_pad"),
]


def case(name, tip):
    model = pin.buildModelFromUrdf(str(ROOT / "examples" / "robots" / f"{name}.urdf"), mimic=True)
    keep = set()
    j = model.frames[model.getFrameId(tip)].parentJoint
    while j > 0:
        keep.add(j)
        j = model.parents[j]
    locked = [i for i in range(1, model.njoints) if i not in keep]
    reduced = pin.buildReducedModel(model, locked, pin.neutral(model))
    fid = reduced.getFrameId(tip)
    rng = np.random.default_rng(17)
    lo, hi = reduced.lowerPositionLimit, reduced.upperPositionLimit
    configs = [np.clip(np.zeros(reduced.nq), lo, hi)]
    configs += [lo + (hi - lo) * rng.random(reduced.nq) for _ in range(5)]
    out = []
    for q in configs:
        # A fresh data for each configuration: Pinocchio 4.1's CRBA with mimic joints, on a
        # data reused from an earlier configuration, was seen to return a wrong coupling term.
        data = reduced.createData()
        pin.forwardKinematics(reduced, data, q)
        pin.updateFramePlacements(reduced, data)
        pin.computeJointJacobians(reduced, data, q)
        jac = pin.getFrameJacobian(reduced, data, fid, pin.LOCAL_WORLD_ALIGNED)
        m = pin.crba(reduced, reduced.createData(), q)
        m = np.triu(m) + np.triu(m, 1).T
        g = pin.computeGeneralizedGravity(reduced, reduced.createData(), q)
        out.append({
            "q": q.tolist(),
            "tip": data.oMf[fid].homogeneous.tolist(),
            "jacobian": jac.tolist(),
            "crba": m.tolist(),
            "gravity": g.tolist(),
        })
    coords = [reduced.names[i] for i in range(1, reduced.njoints)
              if reduced.joints[i].shortname() != "JointModelMimic"]
    return {"robot": name, "tip": tip, "coordinates": coords, "configs": out}


def main():
    fixture = {"pinocchio": pin.__version__, "cases": [case(n, t) for n, t in CASES]}
    path = ROOT / "tests" / "fixtures" / "mimic_pinocchio.json"
    path.write_text(json.dumps(fixture, indent=1) + "\n")
    print(f"{path}: {[c['coordinates'] for c in fixture['cases']]}")


if __name__ == "__main__":
    main()
