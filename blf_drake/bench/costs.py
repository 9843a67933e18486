"""The bench's cost cases: what one regressor sample, one Yd-table lookup,
one table build and one controller evaluation cost.

- :func:`bench_regressor`: µs per sample of each way to get Y, and of the
  table lookup the controller uses, against one inverse-dynamics evaluation
  (set q, v; force elements; ``CalcInverseDynamics``) on the same states:
  ``online`` is what ``JointTorqueRegressor.calc`` takes for one sample
  (spatial Newton–Euler, the scenario's base columns), ``autodiff_*`` the
  AutoDiff reference, ``batched_*`` the table builder's per-sample cost.
- :func:`bench_yd_table`: time to build the table for 10 s at 1 ms, per arm.
- :func:`bench_scaling`: random revolute arms of 2 to 14 joints, cost of
  one controller evaluation (τ and θ̂' at a fixed context, table mode) and
  of one regressor sample against n.
"""

from __future__ import annotations

import itertools
import statistics
import time
from collections.abc import Callable
from functools import partial

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    MultibodyForces,
    RevoluteJoint,
    SpatialInertia,
)
from pydrake.systems.framework import DiagramBuilder

from blf_drake.bench.loops import DESIGN
from blf_drake.bench.rounds import median_of, ratio_keys, ratio_summary
from blf_drake.bench.slices import interleave_slices
from blf_drake.law.barriers import make_gain_design
from blf_drake.law.control_law import ControlGains
from blf_drake.model.desired_regressor import (
    BatchedJointTorqueRegressor,
    DesiredRegressorTable,
)
from blf_drake.model.paper_regressor import TwoLinkPaperRegressor
from blf_drake.model.regressor import JointTorqueRegressor
from blf_drake.model.trajectories import SineRamp
from blf_drake.scenario import PreparedScenario
from blf_drake.systems.controller import ConstrainedAdaptiveController
from blf_drake.systems.diagram import MakeArmPlant, MakeRegressor

TABLE_SECONDS, TABLE_PERIOD = 10.0, 1e-3
SCALING_JOINTS = (2, 4, 7, 10, 14)


# --------------------------------------------------------------- regressor


def _per_call_us(function: Callable, arguments: list) -> float:
    start = time.perf_counter()
    for args in arguments:
        function(*args)
    return (time.perf_counter() - start) / len(arguments) * 1e6


def _batch_us(batched, q, v, vd) -> float:
    start = time.perf_counter()
    batched.calc(q, v, vd)
    return (time.perf_counter() - start) / len(q) * 1e6


#: Slices of a regressor round: the variants take turns every
#: samples / REGRESSOR_SLICES samples (:mod:`blf_drake.bench.slices`).
REGRESSOR_SLICES = 20


class _PerSample:
    """A per-sample variant as a sliced run: slice k calls ``function`` on
    the k-th chunk of ``arguments``."""

    def __init__(self, function: Callable, arguments: list, slices: int):
        self.function, self.arguments = function, arguments
        edges = np.linspace(0, len(arguments), slices + 1).round().astype(int)
        self.chunks = [arguments[a:b] for a, b in itertools.pairwise(edges)]

    def advance(self, k: int) -> None:
        function = self.function
        for args in self.chunks[k]:
            function(*args)

    def finish(self) -> dict:
        return {"samples": len(self.arguments)}


class _Batch:
    """A batched variant as a sliced run: one call on every sample, in the
    first slice (a batch cut in chunks would time smaller batches)."""

    def __init__(self, batched, q, v, vd, slices: int):
        self.batched, self.q, self.v, self.vd = batched, q, v, vd

    def advance(self, k: int) -> None:
        if k == 0:
            self.batched.calc(self.q, self.v, self.vd)

    def finish(self) -> dict:
        return {"samples": len(self.q)}


def bench_regressor(
    scenarios: dict[str, PreparedScenario],
    tables: dict[str, DesiredRegressorTable],
    samples: int,
    rounds: int | Callable[[float], int],
    slices: int = REGRESSOR_SLICES,
) -> list[dict]:
    """µs per sample of each variant of Y (and of one table lookup) per arm,
    the variants in interleaved rounds of ``slices`` slices
    (:mod:`blf_drake.bench.slices`): each ratio to one inverse dynamics is
    the median of the rounds' ratios."""
    rows = []
    rng = np.random.default_rng(0)
    slices = max(1, min(slices, samples))
    for arm, prepared in scenarios.items():
        plant = MakeArmPlant(DiagramBuilder(), prepared.scenario.arm_source())
        table = tables[arm]
        times = rng.uniform(0.0, table.duration, samples)
        states = [prepared.trajectory.Eval(t) for t in times]
        q, v, vd = (np.array([s[i] for s in states]) for i in range(3))

        full = JointTorqueRegressor(plant, base=False)
        base = JointTorqueRegressor(plant, base=True)
        per_sample = {
            "inverse_dynamics": (_inverse_dynamics(plant), states),
            "online": (base.calc, states),
            "online_full": (full.calc, states),
            "autodiff_full": (full.calc_autodiff, states),
            "autodiff_base": (base.calc_autodiff, states),
            "table_lookup": (table, [(t,) for t in times]),
        }
        num_parameters = {
            "online_full": full.num_parameters,
            "autodiff_full": full.num_parameters,
            "batched_full": full.num_parameters,
            "table_lookup": table.shape[1],
        }
        if plant.num_velocities() == 2:
            paper = TwoLinkPaperRegressor(plant)
            per_sample["paper_closed_form"] = (paper.calc, states)
            num_parameters["paper_closed_form"] = paper.num_parameters
        cases = {
            name: partial(_PerSample, function, arguments)
            for name, (function, arguments) in per_sample.items()
        }
        for name, regressor in (("batched_full", full), ("batched_base", base)):
            cases[name] = partial(
                _Batch, BatchedJointTorqueRegressor(regressor), q, v, vd
            )
        entries, _ = interleave_slices(cases, rounds, slices)
        for name in cases:
            ratios = ratio_summary(entries, name, "inverse_dynamics")
            rows.append(
                {
                    "arm": arm,
                    "variant": name,
                    "us_per_sample": median_of(entries, name) / samples * 1e6,
                    **ratio_keys("ratio_to_inverse_dynamics", ratios, "ratio"),
                    "repetitions": len(entries),
                    "slices": slices,
                    "p": num_parameters.get(name, base.num_parameters),
                }
            )
    return rows


def _inverse_dynamics(plant: MultibodyPlant) -> Callable:
    """τ = M vd + C v + G + Fd v at (q, v, vd): what Y θ replaces."""
    context = plant.CreateDefaultContext()
    forces = MultibodyForces(plant)

    def inverse_dynamics(q, v, vd):
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        plant.CalcForceElementsContribution(context, forces)
        return plant.CalcInverseDynamics(context, vd, forces)

    return inverse_dynamics


# ----------------------------------------------------------------- Yd table


def scenario_regressor(prepared: PreparedScenario):
    """The regressor the scenario's controller uses (same columns)."""
    s = prepared.scenario
    return MakeRegressor(MakeArmPlant(DiagramBuilder(), s.arm_source()), s.regressor)


def bench_yd_table(
    scenarios: dict[str, PreparedScenario], repetitions: int
) -> tuple[list[dict], dict[str, DesiredRegressorTable]]:
    """Build time of the 10 s, 1 ms table per arm; returns the tables too."""
    rows, tables = [], {}
    for arm, prepared in scenarios.items():
        regressor = scenario_regressor(prepared)
        seconds = []
        for _ in range(repetitions):
            table = DesiredRegressorTable(
                regressor, prepared.trajectory, TABLE_SECONDS, TABLE_PERIOD
            )
            seconds.append(table.build_seconds)
        tables[arm] = table
        rows.append(
            {
                "arm": arm,
                "seconds": statistics.median(seconds),
                "regressor": prepared.scenario.regressor,
                "duration_s": TABLE_SECONDS,
                "period_s": TABLE_PERIOD,
                "samples": len(table.times),
                "interpolation": table.interpolation,
                "megabytes": table.nbytes / 1e6,
            }
        )
    return rows, tables


# ------------------------------------------------------------------ scaling


def random_revolute_arm(n: int, seed: int) -> MultibodyPlant:
    """A random serial arm of n actuated, damped revolute joints under gravity."""
    rng = np.random.default_rng(seed)
    plant = MultibodyPlant(0.0)
    parent = plant.world_body()
    for i in range(1, n + 1):
        # A box of random size and mass with its center at a random offset
        # from the body origin (the shift takes the inertia to Bo).
        M_BBcm = SpatialInertia.SolidBoxWithMass(
            rng.uniform(0.5, 5.0), *rng.uniform(0.05, 0.3, 3)
        )
        link = plant.AddRigidBody(f"link_{i}", M_BBcm.Shift(-rng.uniform(-0.1, 0.1, 3)))
        quaternion = rng.standard_normal(4)
        X_PJ = RigidTransform(
            RotationMatrix(Quaternion(quaternion / np.linalg.norm(quaternion))),
            rng.uniform(-0.3, 0.3, 3),
        )
        frame = plant.AddFrame(
            FixedOffsetFrame(f"joint_{i}_parent", parent.body_frame(), X_PJ)
        )
        axis = rng.standard_normal(3)
        joint = plant.AddJoint(
            RevoluteJoint(
                f"joint_{i}",
                frame,
                link.body_frame(),
                axis / np.linalg.norm(axis),
                damping=rng.uniform(0.1, 1.0),
            )
        )
        plant.AddJointActuator(f"motor_{i}", joint)
        parent = link
    plant.Finalize()
    return plant


def bench_scaling(evaluations: int, repetitions: int) -> list[dict]:
    """Per random arm of n joints: µs of a controller evaluation, of Y, of ID."""
    rows = []
    duration = 2.0
    for n in SCALING_JOINTS:
        plant = random_revolute_arm(n, seed=n)
        regressor = JointTorqueRegressor(plant, base=True)
        p = regressor.num_parameters
        trajectory = SineRamp(np.full(n, 0.5), 1.0 + 0.1 * np.arange(n), 0.3)
        table = DesiredRegressorTable(regressor, trajectory, duration)
        controller = ConstrainedAdaptiveController(
            plant,
            regressor,
            make_gain_design(DESIGN, np.full(n, 100.0), np.full(n, 0.05)),
            ControlGains(np.ones(n), np.ones(n), np.ones(p), 0.25, (1, 0), (1, 0)),
            np.zeros(p),
            desired_regressor=table,
        )
        rng = np.random.default_rng(n)
        times = rng.uniform(0.0, duration, evaluations).tolist()
        states = [trajectory.Eval(t) for t in times]
        q, v, vd = (np.array([s[i] for s in states]) for i in range(3))
        variants = {
            "controller_eval_us": partial(
                _controller_eval_us, controller, trajectory, times
            ),
            "table_lookup_us": partial(_per_call_us, table, [(t,) for t in times]),
            "online_base_us": partial(_per_call_us, regressor.calc, states),
            "autodiff_base_us": partial(_per_call_us, regressor.calc_autodiff, states),
            "batched_base_us": partial(
                _batch_us, BatchedJointTorqueRegressor(regressor), q, v, vd
            ),
            "inverse_dynamics_us": partial(
                _per_call_us, _inverse_dynamics(plant), states
            ),
        }
        measured = {name: [] for name in variants}
        for _ in range(repetitions):
            for name, measure in variants.items():
                measured[name].append(measure())
        row = {"n": n, "p": p}
        row.update({k: statistics.median(values) for k, values in measured.items()})
        row["controller_over_inverse_dynamics"] = (
            row["controller_eval_us"] / row["inverse_dynamics_us"]
        )
        rows.append(row)
    return rows


def _controller_eval_us(
    controller: ConstrainedAdaptiveController, trajectory, times: list[float]
) -> float:
    """µs per evaluation of τ and θ̂' at a fixed context, at each time of ``times``.

    Setting a new time invalidates Yd, and with it τ and θ̂' (cache entries):
    each evaluation recomputes them, as a simulation step does.
    """
    context = controller.CreateDefaultContext()
    qd, qd_dot, qd_ddot = trajectory.Eval(0.5)
    controller.GetInputPort("estimated_state").FixValue(
        context, np.concatenate([qd + 0.01, qd_dot])
    )
    controller.GetInputPort("desired_state").FixValue(
        context, np.concatenate([qd, qd_dot])
    )
    controller.GetInputPort("desired_acceleration").FixValue(context, qd_ddot)
    tau = controller.GetOutputPort("generalized_force")
    start = time.perf_counter()
    for t in times:
        context.SetTime(t)
        tau.Eval(context)
        controller.EvalTimeDerivatives(context)
    return (time.perf_counter() - start) / len(times) * 1e6


def growth_exponent(rows: list[dict], key: str) -> float:
    """c in cost ∝ nᶜ: least-squares slope of log(cost) against log(n)."""
    n = np.log([row["n"] for row in rows])
    cost = np.log([row[key] for row in rows])
    return float(np.polyfit(n, cost, 1)[0])
