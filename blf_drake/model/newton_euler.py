r"""The joint-torque regressor at one state by spatial Newton–Euler.

:class:`NewtonEulerRegressor` gives Y(q, v, vd) of
:class:`blf_drake.model.regressor.JointTorqueRegressor` (same parameters, same
columns) in a few dozen numpy calls: it is vectorized over the bodies and
joints of the arm, one state at a time (the online path: Slotine–Li,
``desired_regressor: online``). :class:`blf_drake.model.desired_regressor.
BatchedJointTorqueRegressor` is vectorized over many states instead.

Spatial vectors are in world coordinates about the world origin
(Featherstone's notation): motions (ω, v), forces (n, f), power m · f. For a
moving body B at pose (R, p) = (R_WB, p_WBo), with P = [p]× R,

    X_B = [[R, 0], [P, R]]   (motions, B to W),
    X*_B = [[R, P], [0, R]]  (forces, B to W),   X*_Bᵀ: motions, W to B.

The joint of velocity i has the spatial axis S_i = X_B ŝ_i, with ŝ_i =
σ (â, p_J × â) for a revolute joint (axis â through p_J, both in B) and
σ (0, â) for a prismatic one, B the joint's body on the side away from the
world and σ = −1 where B is the joint's parent (a reversed joint). With
path(B) the joints between B and the world and B(i) the body joint i moves,

    V_B = Σ_{i ∈ path(B)} S_i v_i,
    A_B = (0, −g) + Σ_{i ∈ path(B)} (S_i vd_i + (V_B(i) ×m S_i) v_i),

gravity entering as an acceleration of the base. In B about Bo,
(ω, v) = X*_Bᵀ V_B and (α, a') = X*_Bᵀ A_B, and a = a' + ω × v is the
acceleration of Bo. The force B needs, in B about Bo, is linear in
θ_B = [m, h = m c, I_BBo] (the regressor's block of B),

    n = I α + ω × (I ω) + h × a,   f = m a + α × h + ω × (ω × h),

i.e. (n, f) = F_B θ_B, with F_B (6 × 10) linear in the features
φ_B = [α, a', ω (ω, v)ᵀ] (24 numbers): F_B = φ_B Φ for a constant Φ. Each
joint on B's path carries it to the world:

    Y[i, block of B] = S_iᵀ X*_B F_B  for i ∈ path(B), 0 otherwise,

and the damping and reflected-inertia columns are Y[i, d_i] = v_i and
Y[i, r_i] = vd_i. Kinematics and gravity are the plant's when this object is
built (as for the regressor it serves).
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex

#: Swaps the halves of a 6-vector (Π).
_SWAP = np.array([3, 4, 5, 0, 1, 2])


def _skew(x: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def _force_block(phi: np.ndarray) -> np.ndarray:
    """F_B (6 × 10, rows n then f) at the features φ = [α, a', ω (ω, v)ᵀ],
    each product read as an independent number (F_B is linear in them)."""
    alpha, a_prime = phi[0:3], phi[3:6]
    outer = phi[6:24].reshape(3, 6)  # ω (ω, v)ᵀ, row by row
    ww, wv = outer[:, 0:3], outer[:, 3:6]
    # ω × v = (ω1 v2 − ω2 v1, ω2 v0 − ω0 v2, ω0 v1 − ω1 v0).
    a = a_prime + np.array(
        [wv[1, 2] - wv[2, 1], wv[2, 0] - wv[0, 2], wv[0, 1] - wv[1, 0]]
    )
    F = np.zeros((6, 10))
    # n: h × a = −[a]× h; I α + ω × (I ω) over the 6 inertia entries.
    F[0:3, 1:4] = -_skew(a)
    epsilon = np.zeros((3, 3, 3))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        epsilon[i, j, k], epsilon[i, k, j] = 1.0, -1.0
    for column, (r, s) in enumerate(((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))):
        unit = np.zeros((3, 3))
        unit[r, s] = unit[s, r] = 1.0  # ∂I/∂(this entry), I symmetric
        # (ω × (I ω))_k = ε_kij ω_i I_jl ω_l = ε_kij I_jl (ω ωᵀ)_il.
        F[0:3, 4 + column] = unit @ alpha + np.einsum("kij,jl,il->k", epsilon, unit, ww)
    # f: m a + (α× + ω× ω×) h, with ω× ω× = ω ωᵀ − |ω|² 1.
    F[3:6, 0] = a
    F[3:6, 1:4] = _skew(alpha) + ww - np.trace(ww) * np.eye(3)
    return F


#: Φ, (30, 60): F_B (flattened) = φ_B Φ, φ_B = [ω, v, α, a', ω (ω, v)ᵀ]
#: (its first six rows, for (ω, v), are zero: F_B is linear in φ_B's rest).
FEATURE_MAP = np.vstack(
    [np.zeros((6, 60)), [_force_block(row).ravel() for row in np.eye(24)]]
)


def _force_transform(X_AB: RigidTransform) -> np.ndarray:
    """X*_AB = [[R, [p]× R], [0, R]]: forces (n, f) from B to A."""
    R, p = X_AB.rotation().matrix(), X_AB.translation()
    X = np.zeros((6, 6))
    X[0:3, 0:3] = X[3:6, 3:6] = R
    X[0:3, 3:6] = _skew(p) @ R
    return X


def _index_or_slice(indices: np.ndarray) -> slice | np.ndarray:
    """A slice for consecutive indices: numpy then takes a view, not a copy."""
    if len(indices) and np.array_equal(indices, np.arange(indices[0], indices[-1] + 1)):
        return slice(int(indices[0]), int(indices[-1]) + 1)
    return indices


class ArmTree:
    """The constants of the recursion for an arm: its tree from the world,
    each moving body's X*_PB(q) = C0 + u C1 + w C2 (module docstring), the
    joint axes ŝ_i and which joints move which body.

    Attributes (n velocities, m moving bodies in tree order)
    ----------
    order : the moving bodies' indices in tree order (parents first).
    C : (m, 3, 36) the flattened C0, C1, C2 of each body.
    G : (3 m, 3 n + 1) [1, u, w] of every body = G [sin q, q, 1 − cos q, 1].
    H : (3 n + 1, 36 m) every X*_PB, flattened = [sin q, q, 1 − cos q, 1] H.
    static_poses : (s, 6, 6) X*_WB of the bodies welded to the world.
    parent_slots : per moving body, its parent's row in [moving, static].
    axes : (n, 6) ŝ_i in the body joint i moves, (ω, v).
    body_of_velocity : (n,) that body's row (a slice where consecutive).
    path_mask : (m, n) 1 where joint i lies between body k and the world.
    gravity : (3,) the plant's gravity vector.
    """

    def __init__(self, plant: MultibodyPlant, bodies):
        context = plant.CreateDefaultContext()
        n = plant.num_velocities()
        inboard, tree_order = _tree(plant)
        moving = {body.index() for body in bodies}
        self.order = [b for b in tree_order if b in moving]
        position = {b: k for k, b in enumerate(self.order)}
        static = [b for b in inboard if b not in position]
        nm = len(self.order)
        self.num_velocities, self.num_moving = n, nm
        self.position = position
        self.static_poses = np.array(
            [
                _force_transform(plant.EvalBodyPoseInWorld(context, plant.get_body(b)))
                for b in static
            ]
        )
        slot = position | {b: nm + k for k, b in enumerate(static)}
        self.parent_slots = [slot[inboard[b][1]] for b in self.order]
        self.C = np.zeros((nm, 3, 36))
        G = np.zeros((nm, 3, 3 * n + 1))
        G[:, 0, 3 * n] = 1.0
        self.axes = np.zeros((n, 6))
        body_of_velocity = np.zeros(n, dtype=int)
        self.path_mask = np.zeros((nm, n))
        paths = {b: [] for b in static}
        for k, b in enumerate(self.order):
            joint, parent = inboard[b]
            X_JpF = joint.frame_on_parent().CalcPoseInBodyFrame(context)
            X_JcM = joint.frame_on_child().CalcPoseInBodyFrame(context)
            # X_PB = L X_FM(σ q) Rr: the joint's frames F (on its parent body)
            # and M (on its child) taken from P to B.
            reversed_ = joint.child_body().index() == parent
            if reversed_:
                L, Rr, sigma = X_JcM, X_JpF.inverse(), -1.0
            else:
                L, Rr, sigma = X_JpF, X_JcM.inverse(), 1.0
            E = np.zeros((3, 6, 6))
            E[0] = np.eye(6)
            kind = joint.type_name()
            path = list(paths[parent])
            if kind == "weld":
                X_FM = joint.X_FM()
                E[0] = _force_transform(X_FM.inverse() if reversed_ else X_FM)
            else:
                i = joint.velocity_start()
                if kind == "revolute":
                    axis = joint.revolute_axis()
                    K = _skew(axis)
                    for block in (slice(0, 3), slice(3, 6)):
                        E[1, block, block], E[2, block, block] = K, K @ K
                    G[k, 1, i], G[k, 2, 2 * n + i] = sigma, 1.0
                elif kind == "prismatic":
                    axis = joint.translation_axis()
                    E[1, 0:3, 3:6] = _skew(axis)
                    G[k, 1, n + i] = sigma
                else:
                    raise ValueError(f"joint '{joint.name()}' of type '{kind}'")
                # The joint's frame on B's side, and its axis, in B.
                X_BJ = Rr.inverse()
                axis_B = X_BJ.rotation().multiply(axis)
                if kind == "revolute":
                    self.axes[i, 0:3] = sigma * axis_B
                    self.axes[i, 3:6] = sigma * np.cross(X_BJ.translation(), axis_B)
                else:
                    self.axes[i, 3:6] = sigma * axis_B
                body_of_velocity[i] = k
                path.append(i)
            paths[b] = path
            self.path_mask[k, path] = 1.0
            X_L, X_Rr = _force_transform(L), _force_transform(Rr)
            self.C[k] = [(X_L @ E_m @ X_Rr).ravel() for E_m in E]
        self.G = G.reshape(3 * nm, 3 * n + 1)
        # All X*_PB at once: their entries = [sin q, q, 1 − cos q, 1] H.
        self.H = np.einsum("bkm,bkj->mbj", G, self.C).reshape(3 * n + 1, 36 * nm)
        self.body_of_velocity = _index_or_slice(body_of_velocity)
        self.gravity = plant.gravity_field().gravity_vector().copy()


class NewtonEulerRegressor:
    """Y(q, v, vd) at one state, vectorized over bodies (module docstring).

    Parameters
    ----------
    plant : the finalized plant (fixed base, revolute, prismatic and weld
        joints, as :class:`blf_drake.model.regressor.JointTorqueRegressor` checks).
    bodies : the moving bodies, in the order of the regressor's blocks.
    joints : the joints with a velocity, in the order of the damping and
        reflected-inertia columns.
    columns : the full regressor's columns to return (base or all).

    Not thread-safe: every call writes the same buffers (the array it
    returns is its own).
    """

    def __init__(self, plant: MultibodyPlant, bodies, joints, columns):
        tree = ArmTree(plant, bodies)
        n, nm = tree.num_velocities, tree.num_moving
        self._n, self._nm = n, nm
        self._H = tree.H
        # S_i = X_B ŝ_i with X_B = Π X*_B Π (Π swaps the halves): ŝ is kept
        # swapped, and X*_B Π ŝ is written into a view that swaps it back.
        self._axes_swapped = tree.axes[:, _SWAP].reshape(n, 1, 6, 1)
        self._S = np.empty((n, 6))
        self._S_out = self._S.reshape(n, 2, 3, 1)[:, ::-1]
        self._body_of_velocity = tree.body_of_velocity
        # A_B sums the joints' terms and the base's (0, −g): mask [path, 1].
        self._path_mask = tree.path_mask
        self._path_mask_base = np.hstack([tree.path_mask, np.ones((nm, 1))])
        self._mask_T = np.ascontiguousarray(tree.path_mask.T)[:, :, None]
        self._Z = np.zeros((n + 1, 6))
        self._Z[n, 3:6] = -tree.gravity

        self._trig = np.empty(3 * n + 1)
        self._trig[3 * n] = 1.0
        self._relative = np.empty((nm, 6, 6))
        self._relative_out = self._relative.reshape(36 * nm)
        # X*_WB of the moving bodies (tree order), then of the static ones.
        poses = np.concatenate([np.zeros((nm, 6, 6)), tree.static_poses])
        self._chain = [
            (poses[parent], self._relative[k], poses[k])
            for k, parent in enumerate(tree.parent_slots)
        ]
        self._X_star = poses[:nm]
        self._VA = np.empty((2, nm, 6))  # V_B, then A_B, of every body
        # φ_B, with (ω, v) in front (zero rows of Φ): the body transform and
        # the outer product write straight into it.
        self._phi = np.empty((nm, 30))
        self._phi_motion = self._phi[:, 0:12].reshape(nm, 2, 6)
        self._phi_outer = self._phi[:, 12:30].reshape(nm, 3, 6)
        # The full regressor, blocks in tree order, then damping, then
        # reflected inertia; returned through ``columns`` in the caller's order.
        num_joints = len(joints)
        full_position = np.concatenate(
            [10 * tree.position[b.index()] + np.arange(10) for b in bodies]
            + [10 * nm + np.arange(2 * num_joints)]
        )
        self._columns = full_position[np.asarray(columns)]
        width = 10 * nm + 2 * num_joints
        self._full = np.zeros((n, width))
        self._inertial = self._full[:, : 10 * nm].reshape(n, nm, 10)
        assert np.shares_memory(self._inertial, self._full)  # a view, written into
        rows = np.array([joint.velocity_start() for joint in joints], dtype=int)
        flat = self._full.reshape(-1)
        if np.array_equal(rows, np.arange(n)):
            # Joints in velocity order: the two diagonals are strided views.
            start = 10 * nm
            self._damping = flat[start : start + n * (width + 1) : width + 1]
            self._reflected = flat[start + n : start + n + n * (width + 1) : width + 1]
            self._rows = None
        else:
            self._rows = rows
            self._damping_at = (rows, 10 * nm + np.arange(num_joints))
            self._reflected_at = (rows, 10 * nm + num_joints + np.arange(num_joints))

    def calc(self, q: np.ndarray, v: np.ndarray, vd: np.ndarray) -> np.ndarray:
        """Y(q, v, vd), (n, number of columns)."""
        n = self._n
        trig = self._trig
        np.sin(q, out=trig[:n])
        trig[n : 2 * n] = q
        np.cos(q, out=trig[2 * n : 3 * n])
        np.subtract(1.0, trig[2 * n : 3 * n], out=trig[2 * n : 3 * n])
        # Every X*_PB at once, then X*_WB down the tree.
        np.dot(trig, self._H, out=self._relative_out)
        for parent, relative, pose in self._chain:
            np.dot(parent, relative, out=pose)
        X_star = self._X_star
        np.matmul(
            X_star[self._body_of_velocity].reshape(n, 2, 3, 6),
            self._axes_swapped,
            out=self._S_out,
        )
        S = self._S
        VA = self._VA
        vS = v[:, None] * S
        np.dot(self._path_mask, vS, out=VA[0])
        # V_B(i) ×m S_i v_i, the bilinear cross as one product (CROSS).
        outer = VA[0][self._body_of_velocity][:, :, None] * vS[:, None, :]
        Z = self._Z
        np.multiply(vd[:, None], S, out=Z[:n])
        Z[:n] += outer.reshape(n, 36).dot(CROSS)
        np.dot(self._path_mask_base, Z, out=VA[1])
        # In each body: (ω, v) and (α, a'), rows of (X*ᵀ [V A])ᵀ.
        np.matmul(VA.transpose(1, 0, 2), X_star, out=self._phi_motion)
        phi = self._phi
        np.multiply(phi[:, 0:3, None], phi[:, None, 0:6], out=self._phi_outer)
        F = phi.dot(FEATURE_MAP).reshape(self._nm, 6, 10)
        np.multiply(
            (S @ (X_star @ F)).transpose(1, 0, 2), self._mask_T, out=self._inertial
        )
        if self._rows is None:
            self._damping[:] = v
            self._reflected[:] = vd
        else:
            self._full[self._damping_at] = v[self._rows]
            self._full[self._reflected_at] = vd[self._rows]
        return self._full[:, self._columns]


def _cross_tensor() -> np.ndarray:
    """E (36, 6) with (V ⊗ U) E = V ×m U = (ω × u_ω, ω × u_v + v × u_ω)."""
    E = np.zeros((6, 6, 6))
    epsilon = np.zeros((3, 3, 3))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        epsilon[i, j, k], epsilon[i, k, j] = 1.0, -1.0
    # (a × b)_k = ε_kij a_i b_j, stored as E[i, j, k].
    cross = epsilon.transpose(1, 2, 0)
    E[0:3, 0:3, 0:3] = cross  # ω × u_ω
    E[0:3, 3:6, 3:6] = cross  # ω × u_v
    E[3:6, 0:3, 3:6] = cross  # v × u_ω
    return E.reshape(36, 6)


#: (36, 6): (V ⊗ U) CROSS = V ×m U, the motion cross product as a product.
CROSS = _cross_tensor()


def _tree(plant: MultibodyPlant) -> tuple[dict, list]:
    """Breadth first from the world over every joint: {body: (joint, body
    nearer the world)} (the world: None) and the other bodies in that order."""
    world = plant.world_body().index()
    neighbours = {BodyIndex(i): [] for i in range(plant.num_bodies())}
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        parent, child = joint.parent_body().index(), joint.child_body().index()
        neighbours[parent].append((joint, child))
        neighbours[child].append((joint, parent))
    inboard, order, queue = {world: None}, [], [world]
    while queue:
        body = queue.pop(0)
        for joint, other in neighbours[body]:
            if other not in inboard:
                inboard[other] = (joint, body)
                order.append(other)
                queue.append(other)
    return inboard, order
