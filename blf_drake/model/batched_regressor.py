"""``JointTorqueRegressor.calc`` at many states at once: the Yd table's builder.

:class:`BatchedJointTorqueRegressor` is a recursive Newton–Euler regressor
vectorized in numpy over the samples (one body after another), used by
:func:`blf_drake.model.desired_regressor.calc_regressor_batch` to sample Yd along a
desired trajectory. (One state at a time, :mod:`blf_drake.model.newton_euler` is
vectorized over the bodies instead.)
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.tree import BodyIndex

from blf_drake.model.regressor import JointTorqueRegressor

#: Samples per pass of the recursion: the temporaries of one pass, (chunk, 3,
#: 10) at most, stay in cache, and in the allocator's heap rather than being
#: mapped from (and page-faulted in by) the OS at every numpy call.
_CHUNK = 512


class BatchedJointTorqueRegressor:
    r"""``JointTorqueRegressor.calc`` at many states at once, by Newton–Euler.

    Same parameterization and columns as the regressor it is built from
    (full, or the base columns I: Y_base = Y_full[:, I]). Forward pass, per
    body C with inboard joint from parent P (frame F on P, M on C, unit axis
    â, world coordinates, all samples at once):

        ω_C = ω_P + q̇ â,   α_C = α_P + q̈ â + q̇ ω_P × â          (revolute)
        a_Mo = a_Po + α_P × d + ω_P × (ω_P × d)
               [+ 2 q̇ ω_P × â + q̈ â, prismatic],   d = p_Mo − p_Po
        a_Co = a_Mo + α_C × ρ + ω_C × (ω_C × ρ),    ρ = p_Co − p_Mo

    with the world at a = −g (gravity as a base acceleration) and welds as
    joints with q̇ = q̈ = 0. In C's coordinates the force and the moment
    about Co that body C needs are linear in θ_C = [m, h = m c, I_CCo]:

        f = m a + ([α]× + [ω]×²) h,   n = L(α) I + [ω]× L(ω) I − [a]× h,

    (L(x) I = I x), and each joint i on C's path to the world takes
    âᵢ · n + (âᵢ × (p_Co − p_Mᵢ)) · f (revolute) or âᵢ · f (prismatic) of
    it into τ_i. Damping columns are Y[i, d_i] = v_i and reflected-inertia
    columns Y[i, r_i] = vd_i, as in the regressor. Kinematics and gravity
    are the plant's when this object is built.

    Raises
    ------
    ValueError
        If a body's joint is reversed (the body is the joint's parent but
        nearer the world), which this recursion does not handle: use
        ``regressor.calc`` per sample.
    """

    def __init__(self, regressor: JointTorqueRegressor):
        plant = regressor.plant
        context = plant.CreateDefaultContext()
        self._n = plant.num_velocities()
        self._gravity = plant.gravity_field().gravity_vector().copy()
        # Where each full column lands in the output (−1: not a base column).
        # Full columns: 10 per body, then per joint damping, then reflected.
        num_inertial, num_joints = 10 * len(regressor.bodies), len(regressor.joints)
        position = np.full(num_inertial + 2 * num_joints, -1)
        position[regressor.columns] = np.arange(len(regressor.columns))
        self._p = len(regressor.columns)
        block_of_body = {
            body.index(): 10 * k for k, body in enumerate(regressor.bodies)
        }
        # (velocity index, output column) of the damping and reflected columns.
        self._damping, self._reflected = (
            [
                (joint.velocity_start(), position[start + j])
                for j, joint in enumerate(regressor.joints)
                if position[start + j] >= 0
            ]
            for start in (num_inertial, num_inertial + num_joints)
        )
        inboard = {
            plant.get_joint(j).child_body().index(): plant.get_joint(j)
            for j in plant.GetJointIndices()
        }
        self._world = plant.world_body().index()
        # Bodies parent first; each path lists the moving joints from the
        # world to the body as (body the joint moves, velocity index, revolute).
        self._links: list[_Link] = []
        paths = {self._world: ()}
        pending = [BodyIndex(i) for i in range(plant.num_bodies()) if i != self._world]
        while pending:
            ready = [
                b
                for b in pending
                if b in inboard and inboard[b].parent_body().index() in paths
            ]
            if not ready:
                raise ValueError(
                    f"body '{plant.get_body(pending[0]).name()}': its joint to "
                    "the world is reversed or missing; the batched regressor "
                    "needs parent-to-child joints"
                )
            for b in ready:
                joint = inboard[b]
                link = _Link(joint, context)
                parent = joint.parent_body().index()
                moving = () if link.index is None else ((b, link.index, link.revolute),)
                link.path = paths[b] = paths[parent] + moving
                link.rows = _index_or_slice([i for _, i, _ in link.path])
                if b in block_of_body and link.path:
                    block = position[block_of_body[b] : block_of_body[b] + 10]
                    link.local_columns = np.flatnonzero(block >= 0)
                    link.out_columns = _index_or_slice(
                        block[link.local_columns].tolist()
                    )
                self._links.append(link)
            pending = [b for b in pending if b not in paths]

    def calc(
        self,
        q: np.ndarray,
        v: np.ndarray,
        vd: np.ndarray,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """Y at the N states (rows of q, v, vd): (N, n, p), in ``out`` if given."""
        q, v, vd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, v, vd))
        N = len(q)
        if out is None:
            out = np.zeros((N, self._n, self._p))
        else:
            out[...] = 0.0
        for start in range(0, N, _CHUNK):
            chunk = slice(start, min(start + _CHUNK, N))
            self._calc_chunk(q[chunk], v[chunk], vd[chunk], out[chunk])
        return out

    def _calc_chunk(self, q, v, vd, Y) -> None:
        N = len(q)
        zero = np.zeros((N, 3))
        # Per body: R_WB, p_WBo, ω_WB, α_WB and the acceleration of Bo in W.
        kinematics = {
            self._world: (
                np.broadcast_to(np.eye(3), (N, 3, 3)),
                zero,
                zero,
                zero,
                np.tile(-self._gravity, (N, 1)),
            )
        }
        joint_axis, joint_origin = {}, {}  # â_W and p_WMo of each moving joint
        for link in self._links:
            R_WP, p_WP, w_P, al_P, a_P = kinematics[link.parent]
            R_WF = R_WP @ link.R_PF
            p_WM = p_WP + R_WP @ link.p_PF
            R_WM, w_C, al_C = R_WF, w_P, al_P
            if link.index is not None:
                i = link.index
                axis = R_WF @ link.axis_F
                qi, vi, ai = q[:, i, None], v[:, i, None], vd[:, i, None]
                if link.revolute:
                    R_WM = R_WF @ _axis_rotation(link.axis_F, q[:, i])
                    w_C = w_P + vi * axis
                    al_C = al_P + ai * axis + vi * _cross(w_P, axis)
                else:
                    p_WM = p_WM + qi * axis
                joint_axis[link.body], joint_origin[link.body] = axis, p_WM
            d = p_WM - p_WP
            a_M = a_P + _cross(al_P, d) + _cross(w_P, _cross(w_P, d))
            if link.index is not None and not link.revolute:
                a_M += 2.0 * vi * _cross(w_P, axis) + ai * axis
            R_WC = R_WM @ link.R_MC
            p_WC = p_WM + R_WM @ link.p_MC
            rho = p_WC - p_WM
            a_C = a_M + _cross(al_C, rho) + _cross(w_C, _cross(w_C, rho))
            kinematics[link.body] = (R_WC, p_WC, w_C, al_C, a_C)
            if link.local_columns is not None:
                block = _body_block(
                    link, kinematics[link.body], joint_axis, joint_origin
                )
                Y[:, link.rows, link.out_columns] = block[:, :, link.local_columns]
        for i, column in self._damping:
            Y[:, i, column] = v[:, i]
        for i, column in self._reflected:
            Y[:, i, column] = vd[:, i]


def _body_block(link, kinematics, joint_axis, joint_origin) -> np.ndarray:
    """Body C's 10 columns in the rows of the joints on its path, (N, k, 10)."""
    R_WC, p_WC, w_W, al_W, a_W = kinematics
    # x_C = R_WCᵀ x_W, as row vectors: x_Wᵀ R_WC (one batched matmul).
    w, al, a = ((x[:, None, :] @ R_WC)[:, 0] for x in (w_W, al_W, a_W))
    N = len(w)
    F_C = np.zeros((N, 6, 10))  # rows: force f, then moment n about Co
    S_w = _skew(w)
    F_C[:, 0:3, 0] = a
    F_C[:, 0:3, 1:4] = _skew(al) + S_w @ S_w
    F_C[:, 3:6, 1:4] = -_skew(a)
    F_C[:, 3:6, 4:10] = _inertia_action(al) + S_w @ _inertia_action(w)
    # τ_i = [P_f,i  P_n,i] [f; n], the projectors taken to C's coordinates.
    P_W = np.zeros((N, len(link.path), 6))
    for j, (body, _, revolute) in enumerate(link.path):
        axis = joint_axis[body]
        if revolute:
            P_W[:, j, 0:3] = _cross(axis, p_WC - joint_origin[body])
            P_W[:, j, 3:6] = axis
        else:
            P_W[:, j, 0:3] = axis
    P_C = np.concatenate([P_W[:, :, 0:3] @ R_WC, P_W[:, :, 3:6] @ R_WC], axis=2)
    return P_C @ F_C


class _Link:
    """One body and its inboard joint, as the recursion reads them."""

    def __init__(self, joint, context):
        kind = joint.type_name()
        X_PF = joint.frame_on_parent().CalcPoseInBodyFrame(context)
        X_MC = joint.frame_on_child().CalcPoseInBodyFrame(context).inverse()
        if kind == "weld":
            X_PF = X_PF.multiply(joint.X_FM())  # then M coincides with F
            self.axis_F = np.zeros(3)
        elif kind == "revolute":
            self.axis_F = joint.revolute_axis().copy()
        elif kind == "prismatic":
            self.axis_F = joint.translation_axis().copy()
        else:
            raise ValueError(f"joint '{joint.name()}' of type '{kind}'")
        self.body = joint.child_body().index()
        self.parent = joint.parent_body().index()
        self.revolute = kind == "revolute"
        self.index = None if kind == "weld" else joint.velocity_start()
        self.R_PF = X_PF.rotation().matrix()
        self.p_PF = X_PF.translation().copy()
        self.R_MC = X_MC.rotation().matrix()
        self.p_MC = X_MC.translation().copy()
        self.path: tuple = ()
        self.rows: slice | list[int] = []
        self.local_columns: np.ndarray | None = None
        self.out_columns: slice | list[int] = []


def _index_or_slice(indices: list[int]) -> slice | list[int]:
    """A slice for consecutive indices: numpy then indexes a view, no copy."""
    if indices and indices == list(range(indices[0], indices[-1] + 1)):
        return slice(indices[0], indices[-1] + 1)
    return indices


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a × b of (N, 3) arrays (np.cross is slower on this shape)."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=1)


def _skew(x: np.ndarray) -> np.ndarray:
    """(N, 3, 3) matrices [x]× with [x]× y = x × y."""
    S = np.zeros((len(x), 3, 3))
    S[:, 0, 1], S[:, 0, 2] = -x[:, 2], x[:, 1]
    S[:, 1, 0], S[:, 1, 2] = x[:, 2], -x[:, 0]
    S[:, 2, 0], S[:, 2, 1] = -x[:, 1], x[:, 0]
    return S


def _inertia_action(x: np.ndarray) -> np.ndarray:
    """(N, 3, 6) L(x) with I x = L(x) [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]."""
    L = np.zeros((len(x), 3, 6))
    L[:, 0, 0], L[:, 0, 3], L[:, 0, 4] = x[:, 0], x[:, 1], x[:, 2]
    L[:, 1, 1], L[:, 1, 3], L[:, 1, 5] = x[:, 1], x[:, 0], x[:, 2]
    L[:, 2, 2], L[:, 2, 4], L[:, 2, 5] = x[:, 2], x[:, 0], x[:, 1]
    return L


def _axis_rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations by ``angle`` about the unit ``axis`` (Rodrigues)."""
    K = np.array(
        [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]
    )
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)
