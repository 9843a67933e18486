"""The desired regressor Yd(t) = Y(qd(t), qd'(t), qd''(t)) precomputed in time.

Yd depends on time only, so the controller need not compute it online:
:class:`DesiredRegressorTable` samples it once along the desired trajectory
on a uniform grid and interpolates. To build the table fast,
:func:`calc_regressor_batch` evaluates a regressor at all grid samples at
once; for :class:`~blf_drake.regressor.JointTorqueRegressor` it uses
:class:`BatchedJointTorqueRegressor`, a recursive Newton–Euler regressor
vectorized in numpy over the samples.

Symbols: N samples on the grid t_k = k h; n joints; p parameters; the table
row Y_k is Yd(t_k) flattened to n p entries.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.multibody.tree import BodyIndex

from blf_drake.regressor import JointTorqueRegressor
from blf_drake.trajectories import DesiredTrajectory, DrakeTrajectory, SineRamp

#: Interpolation schemes of :class:`DesiredRegressorTable`.
INTERPOLATIONS = ("cubic", "linear")


class DesiredRegressorTable:
    r"""Yd(t) sampled on a grid over [0, duration], interpolated in between.

    With h the grid step, t = (k + s) h, 0 ≤ s ≤ 1, ``"cubic"`` is the C¹
    cubic Hermite interpolant

        Yd(t) ≈ h00(s) Y_k + h10(s) h Y'_k + h01(s) Y_{k+1} + h11(s) h Y'_{k+1},
        h00 = 1 − 3s² + 2s³, h10 = s − 2s² + s³, h01 = 3s² − 2s³, h11 = s³ − s²,

    with slopes Y'_k from the five-point central difference
    (Y_{k−2} − 8 Y_{k−1} + 8 Y_{k+1} − Y_{k+2}) / 12h (one-sided five-point
    formulas at the ends): both are O(h⁴), so the interpolation error is
    O(h⁴ max‖Yd⁗‖). ``"linear"`` is (1 − s) Y_k + s Y_{k+1}, O(h²). Both
    are exact at the grid points t_k, where the samples are the regressor's
    own values.

    Rows are stored as [Y_k; h Y'_k] (cubic) or Y_k (linear), one sample
    after another in one contiguous (N, 2 or 1, n p) array: a lookup reads
    samples k and k+1 as a single (4 or 2, n p) view and takes one small
    product with the weights, allocating nothing but the result.

    Evaluated on the grid (a fixed-step integrator whose step is a multiple
    of h, e.g. RK2 at 1 kHz on a 1 ms grid: every stage falls on a t_k) the
    table is Yd to rounding; between grid points (error-controlled steps)
    the measured error at h = 1 ms is below 2e-12 of max |Yd| (cubic) and
    2e-6 (linear) along the shipped scenarios' trajectories. A trajectory
    whose qd'' has kinks (a C² spline at its knots) has a kink in Yd there:
    the slopes near a knot are then first-order only.

    Parameters
    ----------
    regressor : object with ``calc(q, v, vd) -> (n, p)``.
    trajectory : the desired trajectory, ``Eval(t) -> (qd, qd', qd'')``.
    duration : the table covers [0, duration] (s).
    period : the largest grid step h (s); the step is duration / (N − 1)
        with N − 1 = ceil(duration / period).
    interpolation : ``"cubic"`` (default) or ``"linear"``.

    Attributes
    ----------
    times : (N,) the grid t_k = k h, the last one exactly ``duration``.
    step : the grid step h (s).
    duration, interpolation : as given.
    shape : (n, p), the shape of Yd.
    build_seconds : wall time the build took (sampling the trajectory and
        the regressor, and the slopes).

    Raises
    ------
    ValueError
        On calling it with t outside [0, duration]: the table never
        extrapolates.
    """

    def __init__(
        self,
        regressor,
        trajectory: DesiredTrajectory,
        duration: float,
        period: float = 1e-3,
        interpolation: str = "cubic",
    ):
        if not (np.isfinite(duration) and duration > 0):
            raise ValueError(f"duration = {duration}: must be > 0")
        if not (np.isfinite(period) and 0 < period <= duration):
            raise ValueError(f"period = {period}: must be in (0, duration]")
        if interpolation not in INTERPOLATIONS:
            raise ValueError(
                f"interpolation = '{interpolation}': choose one of "
                f"{', '.join(INTERPOLATIONS)}"
            )
        start = time.perf_counter()
        # 1e-9 keeps a duration that is a whole number of periods (10 s at
        # 1 ms, up to rounding of the quotient) at exactly that many steps.
        steps = max(1, int(np.ceil(duration / period - 1e-9)))
        self.duration = float(duration)
        self.step = self.duration / steps
        self.interpolation = interpolation
        self.times = np.arange(steps + 1) * self.step
        self.times[-1] = self.duration
        q, v, vd = sample_trajectory(trajectory, self.times)
        N, n, p = len(self.times), q.shape[1], regressor.num_parameters
        self.shape = (n, p)
        # Samples (and slopes) are written straight into the table's rows.
        self._rows = np.empty((N, 2 if interpolation == "cubic" else 1, n * p))
        out = self._rows.reshape(N, -1, n, p)[:, 0]  # a view: _rows is contiguous
        calc_regressor_batch(regressor, q, v, vd, out=out)
        if interpolation == "cubic":
            _scaled_slopes(self._rows[:, 0], out=self._rows[:, 1])
        # Row j k + i of the flat view is entry i of sample k (j rows a sample).
        self._flat = self._rows.reshape(-1, n * p)
        self._weights = np.zeros(2 * self._rows.shape[1])
        self.build_seconds = time.perf_counter() - start

    @property
    def nbytes(self) -> int:
        """Memory the table holds, in bytes."""
        return self._rows.nbytes

    def __call__(self, t: float) -> np.ndarray:
        """Returns Yd(t), shape (n, p)."""
        if not 0.0 <= t <= self.duration:
            raise ValueError(
                f"t = {t!r} s is outside the desired-regressor table's range "
                f"[0, {self.duration!r}] s: build the table for the whole run"
            )
        x = t / self.step
        k = min(int(x), len(self.times) - 2)
        s = x - k
        w = self._weights  # reused: one call at a time (the simulator's thread)
        if len(w) == 4:
            s2 = s * s
            s3 = s2 * s
            w[0] = 1.0 - 3.0 * s2 + 2.0 * s3
            w[1] = s - 2.0 * s2 + s3
            w[2] = 3.0 * s2 - 2.0 * s3
            w[3] = s3 - s2
            rows = self._flat[2 * k : 2 * k + 4]  # Y_k, hY'_k, Y_k+1, hY'_k+1
        else:
            w[0], w[1] = 1.0 - s, s
            rows = self._flat[k : k + 2]
        return w.dot(rows).reshape(self.shape)


def _scaled_slopes(Y: np.ndarray, out: np.ndarray) -> None:
    """h Y'(t_k) from samples Y (N, m) by five-point differences, O(h⁴), in out.

    Central (Y_{k−2} − 8Y_{k−1} + 8Y_{k+1} − Y_{k+2}) / 12 inside; the
    one-sided five-point formulas at the two first and two last points.
    With fewer than five samples, np.gradient's second-order differences.
    """
    N = len(Y)
    if N < 5:
        out[...] = np.gradient(Y, axis=0)
        return
    # In place: these arrays are tens of MB, temporaries would dominate.
    inner = out[2:-2]
    np.subtract(Y[3:-1], Y[1:-3], out=inner)
    inner *= 8.0
    inner += Y[:-4]
    inner -= Y[4:]
    inner /= 12.0
    forward = np.array([-25.0, 48.0, -36.0, 16.0, -3.0]) / 12.0
    shifted = np.array([-3.0, -10.0, 18.0, -6.0, 1.0]) / 12.0
    out[0] = forward @ Y[:5]
    out[1] = shifted @ Y[:5]
    out[-1] = -forward @ Y[-1:-6:-1]
    out[-2] = -shifted @ Y[-1:-6:-1]


def sample_trajectory(
    trajectory: DesiredTrajectory, times: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(qd, qd', qd'') at every time, each (N, n).

    :class:`SineRamp` broadcasts over a column of times and a
    :class:`DrakeTrajectory` evaluates all times in one call per derivative;
    any other trajectory is evaluated one time at a time.
    """
    times = np.asarray(times, dtype=float)
    if isinstance(trajectory, SineRamp):
        return trajectory.Eval(times[:, None])
    if isinstance(trajectory, DrakeTrajectory):
        position = trajectory.trajectory
        return tuple(
            np.asarray(x.vector_values(times)).T
            for x in (position, position.MakeDerivative(1), position.MakeDerivative(2))
        )
    samples = [trajectory.Eval(t) for t in times]
    return tuple(np.array([s[i] for s in samples]) for i in range(3))


def calc_regressor_batch(
    regressor,
    q: np.ndarray,
    v: np.ndarray,
    vd: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Y at N states (rows of q, v, vd), shape (N, n, p), written in ``out``.

    Vectorized Newton–Euler for a :class:`JointTorqueRegressor` (see
    :class:`BatchedJointTorqueRegressor`); any other regressor (the paper's
    closed form costs a few µs) is called once per state.
    """
    if isinstance(regressor, JointTorqueRegressor):
        return BatchedJointTorqueRegressor(regressor).calc(q, v, vd, out)
    Y = np.array([regressor.calc(*state) for state in zip(q, v, vd, strict=True)])
    if out is None:
        return Y
    out[...] = Y
    return out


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
