"""Random fixed-base serial arms for the regressor tests.

Each arm has a base body welded to the world at a random pose (it must not
enter the regressor), one random link per letter of ``joint_types`` ("R" for
revolute, "P" for prismatic) on a random joint frame and axis with random
damping, and a tool body welded to the last link (it moves, so it does).
Gravity acts.
"""

from __future__ import annotations

from collections.abc import Container

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    PrismaticJoint,
    RevoluteJoint,
    RotationalInertia,
    SpatialInertia,
    UnitInertia,
    WeldJoint,
)


def random_pose(rng: np.random.Generator, max_offset: float) -> RigidTransform:
    """A uniformly random rotation and an offset in a cube of half-side max_offset."""
    quaternion = rng.standard_normal(4)
    rotation = RotationMatrix(Quaternion(quaternion / np.linalg.norm(quaternion)))
    return RigidTransform(rotation, rng.uniform(-max_offset, max_offset, 3))


def random_spatial_inertia(rng: np.random.Generator) -> SpatialInertia:
    """A physically valid body: a box of random size and mass, rotated and offset."""
    mass = rng.uniform(0.5, 5.0)
    R_BA = random_pose(rng, 0.0).rotation().matrix()
    G_Bcm_A = UnitInertia.SolidBox(*rng.uniform(0.05, 0.4, 3)).CopyToFullMatrix3()
    I_B = mass * R_BA @ G_Bcm_A @ R_BA.T
    I_Bcm_B = RotationalInertia(*np.diag(I_B), I_B[0, 1], I_B[0, 2], I_B[1, 2])
    p_BoBcm_B = rng.uniform(-0.2, 0.2, 3)
    return SpatialInertia.MakeFromCentralInertia(mass, p_BoBcm_B, I_Bcm_B)


def random_serial_arm(
    joint_types: str,
    seed: int,
    *,
    time_step: float = 0.0,
    unactuated: Container[int] = (),
    finalize: bool = True,
) -> MultibodyPlant:
    """Returns a random arm with one joint per letter of ``joint_types``.

    Joints are named ``joint_1``, … and links ``link_1``, …; joint i gets no
    actuator if i is in ``unactuated``.
    """
    rng = np.random.default_rng(seed)
    plant = MultibodyPlant(time_step)
    base = plant.AddRigidBody("base", random_spatial_inertia(rng))
    X_WB = random_pose(rng, 0.3)
    plant.AddJoint(WeldJoint("base_weld", plant.world_frame(), base.body_frame(), X_WB))
    parent = base
    for i, joint_type in enumerate(joint_types, start=1):
        link = plant.AddRigidBody(f"link_{i}", random_spatial_inertia(rng))
        X_PJ = random_pose(rng, 0.5)
        frame_on_parent = plant.AddFrame(
            FixedOffsetFrame(f"joint_{i}_parent", parent.body_frame(), X_PJ)
        )
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        damping = rng.uniform(0.1, 2.0)
        if joint_type == "R":
            joint = RevoluteJoint(
                f"joint_{i}", frame_on_parent, link.body_frame(), axis, damping=damping
            )
        elif joint_type == "P":
            joint = PrismaticJoint(
                f"joint_{i}",
                frame_on_parent,
                link.body_frame(),
                axis,
                pos_lower_limit=-0.5,
                pos_upper_limit=0.5,
                damping=damping,
            )
        else:
            raise ValueError(f"joint type '{joint_type}': use 'R' or 'P'")
        joint = plant.AddJoint(joint)
        if i not in unactuated:
            plant.AddJointActuator(f"motor_{i}", joint)
        parent = link
    tool = plant.AddRigidBody("tool", random_spatial_inertia(rng))
    X_LT = random_pose(rng, 0.2)
    plant.AddJoint(WeldJoint("tool_weld", parent.body_frame(), tool.body_frame(), X_LT))
    if finalize:
        plant.Finalize()
    return plant
