#!/usr/bin/env python3
"""Pinocchio's reference for whole URDF trees imported as one arm chain
(tests/fixtures/tree_arm.urdf, examples/robots/torso_7dof.urdf and omni_plate_6r.urdf, for
tests/tests/urdf_tree.rs): the total mass of every link,
and the joint-space inertia (CRBA) of the chain base_link -> tool0 at the zero configuration
with every joint off the chain locked at zero — what wmm's import must reproduce by merging
the off-chain links into the chain's. Not needed by `cargo test`: the output is committed.

    pip install pin
    python3 tools/gen_urdf_tree_fixtures.py
"""
import json
import pathlib

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parent.parent
CASES = [
    (ROOT / "tests" / "fixtures" / "tree_arm.urdf", ["torso_lift", "j1", "j2", "j3", "j4"],
     "tree_arm_pinocchio.json"),
    (ROOT / "examples" / "robots" / "torso_7dof.urdf",
     ["torso_lift"] + [f"arm_joint{k}" for k in range(1, 8)], "torso_7dof_pinocchio.json"),
    (ROOT / "examples" / "robots" / "omni_plate_6r.urdf",
     [f"{j}_joint" for j in ["shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"]],
     "omni_plate_6r_pinocchio.json"),
]


def main():
    for urdf, chain, out in CASES:
        fixture(urdf, chain, out)


def fixture(URDF, CHAIN, name):
    model = pin.buildModelFromUrdf(str(URDF))
    total = pin.computeTotalMass(model)
    locked = [model.getJointId(n) for n in model.names[1:] if n not in CHAIN]
    reduced = pin.buildReducedModel(model, locked, pin.neutral(model))
    assert list(reduced.names[1:]) == CHAIN, list(reduced.names)
    data = reduced.createData()
    q = pin.neutral(reduced)
    m = pin.crba(reduced, data, q)
    m = np.triu(m) + np.triu(m, 1).T
    # The base link's body (base_link and what is fixed to it, in base_link's frame: the
    # universe's inertia once Pinocchio has merged the fixed links) is what the platform
    # carries; the moving bodies after locking carry all the rest.
    base = model.inertias[0]
    chain_mass = sum(reduced.inertias[i].mass for i in range(1, reduced.njoints))
    out = {
        "pinocchio": pin.__version__,
        "chain": CHAIN,
        "moving_mass": total,
        "chain_mass": chain_mass,
        "base_mass": base.mass,
        "base_com": base.lever.tolist(),
        "base_inertia_about_com": base.inertia.tolist(),
        "crba": m.tolist(),
    }
    path = ROOT / "tests" / "fixtures" / name
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"{path}: moving {total} kg, chain {chain_mass} kg, base {base.mass} kg")


if __name__ == "__main__":
    main()
