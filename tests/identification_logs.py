"""Logs for the identification tests, made with Drake's own inverse
dynamics of a true arm the test draws (bodies scaled, a payload added)."""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces, SpatialInertia

from blf_drake.model.arms import add_arm, moving_bodies
from blf_drake.model.regressor import JointTorqueRegressor
from blf_drake.model.run_log import RunLog
from blf_drake.model.true_arm import add_payload

NOISE_Q, NOISE_V, NOISE_TAU = 1e-4, 1e-3, 0.05


def make_plant(arm: str) -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    add_arm(plant, arm)
    plant.Finalize()
    return plant


def true_arm(plant, rng, spread=0.3, payload=1.5):
    """A context of ``plant``: every body's mass and inertia × its own draw
    in 1 ± spread, a point mass ``payload`` on the last body at a drawn point."""
    context = plant.CreateDefaultContext()
    for body in moving_bodies(plant):
        M = body.CalcSpatialInertiaInBodyFrame(context)
        s = rng.uniform(1 - spread, 1 + spread)
        body.SetSpatialInertiaInBodyFrame(
            context, SpatialInertia(s * M.get_mass(), M.get_com(), M.get_unit_inertia())
        )
    if payload:
        p = rng.uniform([-0.03, -0.03, 0.0], [0.03, 0.03, 0.08])
        add_payload(plant, context, moving_bodies(plant)[-1], payload, p)
    return context


def fourier_motion(plant, rng, duration=40.0, h=1e-3, moving=None):
    """q, v, v̇ of a random 5-harmonic Fourier series (period 10 s) inside
    the joint limits; ``moving``: the joints that move (others stay at 0)."""
    n = plant.num_velocities()
    t = np.arange(0.0, duration, h)
    lower = np.maximum(plant.GetPositionLowerLimits(), -2.0)
    upper = np.minimum(plant.GetPositionUpperLimits(), 2.0)
    mid, amp = 0.5 * (lower + upper), 0.07 * (upper - lower)
    harmonics = np.arange(1, 6) * 2 * np.pi / 10.0
    A, B = rng.uniform(-1, 1, (2, n, 5))
    if moving is not None:
        A[~moving] = B[~moving] = 0.0
        mid = np.where(moving, mid, 0.0)
    phase = np.outer(t, harmonics)
    s, c = np.sin(phase), np.cos(phase)
    q = mid + (s @ A.T + c @ B.T) * amp
    v = ((c * harmonics) @ A.T - (s * harmonics) @ B.T) * amp
    vd = (-(s * harmonics**2) @ A.T - (c * harmonics**2) @ B.T) * amp
    return t, q, v, vd


def inverse_dynamics(plant, context, q, v, vd):
    """Drake's M v̇ + C v + G + damping + reflected inertia, row by row."""
    forces = MultibodyForces(plant)
    tau = np.empty_like(q)
    for k in range(len(q)):
        plant.SetPositions(context, q[k])
        plant.SetVelocities(context, v[k])
        plant.CalcForceElementsContribution(context, forces)
        tau[k] = plant.CalcInverseDynamics(context, vd[k], forces)
    return tau


def make_log(plant, context, rng, noise=False, torque="applied", **motion):
    t, q, v, vd = fourier_motion(plant, rng, **motion)
    tau = inverse_dynamics(plant, context, q, v, vd)
    if torque == "sensor":  # link side: the reflected rotor inertia is not in it
        full = JointTorqueRegressor(plant)
        theta = full.parameters(context)
        reflected = slice(len(theta) - len(full.joints), len(theta))
        tau = tau - vd * theta[reflected]
    if noise:
        q = q + NOISE_Q * rng.standard_normal(q.shape)
        v = v + NOISE_V * rng.standard_normal(v.shape)
        tau = tau + NOISE_TAU * rng.standard_normal(tau.shape)
    return RunLog.ForPlant(plant, t, q, v, tau, torque, "test")


def held_out_relative_error(plant, context, base, theta_base, rng, count=40):
    """max over random states (not on the log's path) of
    ‖Y_b θ̂_b − τ_Drake‖ / ‖τ_Drake‖ for the true arm."""
    n = plant.num_velocities()
    lower = np.maximum(plant.GetPositionLowerLimits(), -np.pi)
    upper = np.minimum(plant.GetPositionUpperLimits(), np.pi)
    q = rng.uniform(lower, upper, (count, n))
    v, vd = rng.standard_normal((2, count, n))
    tau = inverse_dynamics(plant, context, q, v, vd)
    return max(
        np.linalg.norm(base.calc(q[k], v[k], vd[k]) @ theta_base - tau[k])
        / np.linalg.norm(tau[k])
        for k in range(count)
    )
