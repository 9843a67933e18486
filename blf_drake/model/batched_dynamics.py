"""Inverse dynamics of an arm at many states at once, for the analysis of a run.

:class:`BatchedInverseDynamics` evaluates

    ID(q, v, vd) = M(q) vd + C(q, v) v + G(q) + Fd v

(gravity and damping each optional, the reflected rotor inertias in M) at N
states in one pass of numpy, with the parameters of a plant context: the
spatial Newton–Euler recursion of :mod:`blf_drake.model.newton_euler` with a sample
axis in front, and each body's force F_B θ_B (its θ_B known) in place of the
regressor's F_B. What the analysis needs, per sample, is then a few passes:
M(q) r = ID(q, 0, r) without gravity or damping, C(q, v) r by polarization of
the Coriolis term, and the full ID.

Against Drake's ``CalcInverseDynamics`` it agrees to rounding (1e-15
relative, tested); it is 10 to 50 times faster per sample than a loop over
Drake's calls because it makes a few dozen numpy calls for all N samples.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context

from blf_drake.model.arms import moving_bodies
from blf_drake.model.newton_euler import _SWAP, CROSS, FEATURE_MAP, ArmTree
from blf_drake.model.regressor import body_parameters, reflected_inertia


def _energy_map() -> np.ndarray:
    """K (10, 36): uᵀ I_B w = θ_Bᵀ K (u ⊗ w) for motions u = (ω_u, v_u),
    w = (ω_w, v_w) in B about Bo, I_B = [[I_BBo, [h]×], [[h]×ᵀ, m 1]]:

        uᵀ I_B w = m v_u · v_w + h · (v_w × ω_u + v_u × ω_w) + ω_uᵀ I_BBo ω_w.
    """
    K = np.zeros((10, 6, 6))
    for a in range(6):
        for b in range(6):
            u, w = np.eye(6)[a], np.eye(6)[b]
            wu, vu, ww, vw = u[:3], u[3:], w[:3], w[3:]
            K[0, a, b] = vu @ vw
            K[1:4, a, b] = np.cross(vw, wu) + np.cross(vu, ww)
            K[4:7, a, b] = wu * ww
            K[7:10, a, b] = [
                wu[0] * ww[1] + wu[1] * ww[0],
                wu[0] * ww[2] + wu[2] * ww[0],
                wu[1] * ww[2] + wu[2] * ww[1],
            ]
    return K.reshape(10, 36)


#: (10, 36): see :func:`_energy_map`.
ENERGY_MAP = _energy_map()


class BatchedInverseDynamics:
    """ID(q, v, vd) at N states, rows of (N, n) arrays (module docstring).

    Kinematics and gravity are the plant's when this object is built; the
    inertias, damping and rotor inertias are those of the context given to
    :meth:`SetParameters` (the plant's defaults until then).
    """

    def __init__(self, plant: MultibodyPlant):
        self._plant = plant
        self._bodies = moving_bodies(plant)
        tree = ArmTree(plant, self._bodies)
        self._tree = tree
        self._n, self._nm = tree.num_velocities, tree.num_moving
        self._axes_swapped = tree.axes[:, _SWAP, None]
        self._mask = tree.path_mask
        self._mask_T = np.ascontiguousarray(tree.path_mask.T)
        # Per velocity index: the joint's damping and reflected inertia.
        joints = [
            plant.get_joint(j)
            for j in plant.GetJointIndices()
            if plant.get_joint(j).num_velocities() > 0
        ]
        self._joints = joints
        self._actuators = [
            [
                plant.get_joint_actuator(a)
                for a in plant.GetJointActuatorIndices()
                if plant.get_joint_actuator(a).joint().index() == joint.index()
            ]
            for joint in joints
        ]
        self.SetParameters(plant.CreateDefaultContext())

    def SetParameters(self, plant_context: Context) -> None:
        """Reads the inertias, damping and rotor inertias from ``plant_context``."""
        theta = np.zeros((self._nm, 10))
        for body in self._bodies:
            theta[self._tree.position[body.index()]] = body_parameters(
                body, plant_context
            )
        # A body's force (n, f) = φ_B W_B, W_B = Φ θ_B (30 × 6).
        self._W = np.einsum("kjc,bc->bkj", FEATURE_MAP.reshape(30, 6, 10), theta)
        # uᵀ I_B w = (u ⊗ w) K θ_B for motions u, w of B in B (:data:`ENERGY_MAP`).
        self._K = theta @ ENERGY_MAP
        self._damping = np.zeros(self._n)
        self._reflected = np.zeros(self._n)
        for joint, actuators in zip(self._joints, self._actuators, strict=True):
            i = joint.velocity_start()
            self._damping[i] = joint.GetDampingVector(plant_context)[0]
            self._reflected[i] = reflected_inertia(actuators, plant_context)

    def positions(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(X*_WB of every moving body (N, m, 6, 6), S (N, n, 6)) at the rows
        of q: what every evaluation at these positions shares."""
        tree = self._tree
        N, nm = len(q), self._nm
        trig = np.concatenate([np.sin(q), q, 1.0 - np.cos(q), np.ones((N, 1))], axis=1)
        # One small product per sample (a stack: a single (N × 3n+1) product
        # would be threaded by OpenBLAS, which a loaded machine makes slow).
        relative = (trig[:, None, :] @ tree.H).reshape(N, nm, 6, 6)
        X = np.empty((N, nm, 6, 6))
        for k, parent in enumerate(tree.parent_slots):
            X_WP = X[:, parent] if parent < nm else tree.static_poses[parent - nm]
            np.matmul(X_WP, relative[:, k], out=X[:, k])
        # S_i = X_B ŝ_i = Π X*_B Π ŝ_i.
        S = (X[:, tree.body_of_velocity] @ self._axes_swapped)[:, :, _SWAP, 0]
        return X, S

    def quadratic_forms(
        self, positions: tuple[np.ndarray, np.ndarray], v: np.ndarray, r: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(rᵀ M(q) r, rᵀ C(q, v) r) at each row, (N,) each, without a pass of
        the recursion: from the bodies' kinetic energy at velocity r,

            rᵀ M r = Σ_B V_B(r)ᵀ I_B V_B(r) + Σ_i I_r,i r_i²,

        and its rate along q̇ = v with r held (½ rᵀ Ṁ r, which is rᵀ C r for
        the Christoffel C, Property 2): with İ_B = V_B(v) ×* I_B − I_B V_B(v) ×m
        and the rate of V_B(r), Ẇ_B = Σ_{i ∈ path(B)} (V_B(i)(v) ×m S_i) r_i,

            rᵀ C r = Σ_B V_B(r)ᵀ I_B (Ẇ_B − V_B(v) ×m V_B(r)),

        each term evaluated in B, where I_B is θ_B's."""
        X, S = positions
        N, n, nm = S.shape[0], self._n, self._nm
        vS = v[:, :, None] * S
        rS = r[:, :, None] * S
        V = self._mask @ vS
        V_r = self._mask @ rS
        moved = V[:, self._tree.body_of_velocity]
        rate = self._mask @ (
            (moved[:, :, :, None] * rS[:, :, None, :]).reshape(N, n, 36) @ CROSS
        )
        rate -= (V[:, :, :, None] * V_r[:, :, None, :]).reshape(N, nm, 36) @ CROSS
        # In each body: u = X*ᵀ V_B(r), w = X*ᵀ (Ẇ_B − V_B(v) ×m V_B(r)).
        u, w = np.moveaxis(np.stack([V_r, rate], axis=2) @ X, 2, 0)
        mass = np.einsum("nbj,nbk,bjk->n", u, u, self._K.reshape(nm, 6, 6))
        coriolis = np.einsum("nbj,nbk,bjk->n", u, w, self._K.reshape(nm, 6, 6))
        return mass + (r * r) @ self._reflected, coriolis

    def torque(
        self,
        positions: tuple[np.ndarray, np.ndarray],
        v: np.ndarray,
        vd: np.ndarray,
        *,
        gravity: bool | np.ndarray = True,
        damping: bool | np.ndarray = True,
    ) -> np.ndarray:
        """ID(q, v, vd), (..., N, n), at the ``positions`` of q
        (:meth:`positions`); without G(q) and Fd v unless ``gravity`` and
        ``damping``. ``v`` and ``vd`` may stack K evaluations in front,
        (K, N, n), with ``gravity`` and ``damping`` then (K,) booleans: one
        pass for all of them."""
        X, S = positions
        N, n, nm = S.shape[0], self._n, self._nm
        stack = v.shape[:-2]
        vS = v[..., None] * S
        V = self._mask @ vS
        moved = V[..., self._tree.body_of_velocity, :]
        bias = (moved[..., :, None] * vS[..., None, :]).reshape(*stack, N, n, 36)
        A = self._mask @ (vd[..., None] * S + bias @ CROSS)
        gravity = np.asarray(gravity, dtype=float).reshape(*stack, 1, 1, 1)
        A[..., 3:6] -= gravity * self._tree.gravity
        # In each body: rows (ω, v) and (α, a') of (X*ᵀ [V A])ᵀ.
        motion = np.stack([V, A], axis=-2) @ X
        omega = motion[..., 0, 0:3]
        outer = omega[..., :, None] * motion[..., 0, None, :]
        phi = np.concatenate(
            [motion.reshape(*stack, N, nm, 12), outer.reshape(*stack, N, nm, 18)],
            axis=-1,
        )
        force = (phi[..., None, :] @ self._W)[..., 0, :]
        F_W = (X @ force[..., None])[..., 0]
        tau = np.einsum("...nik,...nik->...ni", S, self._mask_T @ F_W)
        tau += self._reflected * vd
        damping = np.asarray(damping, dtype=float).reshape(*stack, 1, 1)
        tau += damping * (self._damping * v)
        return tau
