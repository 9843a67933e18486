"""Benchmarks: ``python -m blf_drake.bench [--json OUT.json] [--quick] [--scaling]``.

Everything runs in one process and is reported side by side, as ratios:
absolute times on a shared machine mean little, ratios measured in the same
rounds do. Each case is repeated (median); ``--quick`` makes one repetition
of a short horizon (for the test suite).

- ``closed_loop``: 10 s of each arm, under error-controlled RK3 (accuracy
  1e-6) and fixed-step RK2 at 1 kHz, driven by (a) this project's
  controller (tan design, the scenario's gains, Yd from a
  :class:`~blf_drake.desired_regressor.DesiredRegressorTable`, no loggers),
  (b) Drake's C++ ``InverseDynamicsController`` on an exact copy of the
  plant (kp = 100, kd = 20, ki = 0, qd'' fed forward from the same
  ``DesiredTrajectorySource``), (c) the plant alone at zero torque. The
  headline is ``ratio_to_drake_idc`` = wall time (a) / (b).
- ``regressor``: µs per sample of each way to get Y, and of the table
  lookup the controller uses, against one inverse-dynamics evaluation
  (set q, v; force elements; ``CalcInverseDynamics``) on the same states.
- ``yd_table``: time to build the table for 10 s at 1 ms, per arm.
- ``scaling`` (``--scaling``): random revolute arms of 2 to 14 joints, cost
  of one controller evaluation (τ and θ̂' at a fixed context, table mode)
  and of one regressor sample against n.

The JSON keys listed in :data:`CONTRACT` are a contract; extra keys may be
added.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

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
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from blf_drake.arms import add_arm
from blf_drake.barriers import make_gain_design
from blf_drake.control_law import ControlGains
from blf_drake.controller import ConstrainedAdaptiveController
from blf_drake.desired_regressor import (
    BatchedJointTorqueRegressor,
    DesiredRegressorTable,
)
from blf_drake.diagram import MakeArmPlant, MakeRegressor
from blf_drake.regressor import JointTorqueRegressor, TwoLinkPaperRegressor
from blf_drake.scenario import (
    ControllerConfig,
    DesignConfig,
    InitialStateConfig,
    PreparedScenario,
    Scenario,
    ScenarioError,
    TrajectoryConfig,
    build_loop,
    load_scenario,
    prepare,
)
from blf_drake.simulation import IntegratorSettings
from blf_drake.trajectories import DesiredTrajectorySource, SineRamp

#: Keys every JSON report has (per section, per row).
CONTRACT = {
    "closed_loop": (
        "arm",
        "integrator",
        "wall_s_this",
        "wall_s_drake_idc",
        "wall_s_plant_only",
        "ratio_to_drake_idc",
        "steps_this",
        "steps_drake_idc",
        "realtime_factor",
    ),
    "regressor": ("arm", "variant", "us_per_sample", "ratio_to_inverse_dynamics"),
    "yd_table": ("arm", "seconds"),
}

INTEGRATORS = {
    "rk3_error_control_1e-6": IntegratorSettings("runge_kutta3", 1e-6, 1e-3, True),
    "rk2_fixed_1kHz": IntegratorSettings("runge_kutta2", 1e-6, 1e-3, False),
}
DESIGN = "tan"
#: Drake's inverse-dynamics controller gains (ki = 0).
IDC_KP, IDC_KD = 100.0, 20.0
TABLE_SECONDS, TABLE_PERIOD = 10.0, 1e-3
SCALING_JOINTS = (2, 4, 7, 10, 14)
LONG_RUN_S = 10.0


def iiwa14_scenario() -> Scenario:
    """The shipped ``iiwa14`` scenario, or (until it ships) the same values."""
    try:
        return load_scenario("iiwa14")
    except ScenarioError:
        pass
    n = 7
    return Scenario(
        arm="iiwa14",
        regressor="automatic_base",
        duration=10.0,
        trajectory=TrajectoryConfig(
            kind="sine_ramp",
            amplitude=[0.8, 0.5, 0.7, 0.6, 0.9, 0.7, 1.0],
            frequency=[0.7, 0.9, 1.1, 0.8, 1.3, 1.0, 1.5],
            ramp=0.3,
        ),
        initial_state=InitialStateConfig(
            q=[0.02 * (-1) ** i for i in range(n)], v=[0.0] * n
        ),
        controller=ControllerConfig(
            alpha=[1.0] * n,
            Kr=[1.0] * n,
            Delta=[0.05] * n,
            Gamma=[1.0],
            kn=0.25,
            rho="auto",
            designs={DESIGN: DesignConfig(k=[100.0] * n)},
        ),
        name="iiwa14 (bench)",
    )


def bench_scenarios() -> dict[str, PreparedScenario]:
    """The two arms of the bench: the shipped paper scenario and the iiwa14."""
    return {
        "two_link_direct_drive": prepare(load_scenario("paper")),
        "iiwa14": prepare(iiwa14_scenario()),
    }


def _median_of(run: Callable[[], float], repetitions: int) -> float:
    return statistics.median(run() for _ in range(repetitions))


# ------------------------------------------------------------- closed loop


def make_drake_idc_loop(arm: str, trajectory) -> tuple[Diagram, MultibodyPlant]:
    """The arm under Drake's InverseDynamicsController on an exact model."""
    builder = DiagramBuilder()
    plant = MakeArmPlant(builder, arm)
    model = MultibodyPlant(0.0)
    add_arm(model, arm)
    model.Finalize()
    n = plant.num_velocities()
    idc = builder.AddNamedSystem(
        "controller",
        InverseDynamicsController(
            model,
            kp=np.full(n, IDC_KP),
            ki=np.zeros(n),
            kd=np.full(n, IDC_KD),
            has_reference_acceleration=True,
        ),
    )
    source = builder.AddNamedSystem(
        "desired_trajectory", DesiredTrajectorySource(trajectory)
    )
    builder.Connect(plant.get_state_output_port(), idc.get_input_port_estimated_state())
    builder.Connect(
        source.GetOutputPort("desired_state"), idc.get_input_port_desired_state()
    )
    builder.Connect(
        source.GetOutputPort("desired_acceleration"),
        idc.get_input_port_desired_acceleration(),
    )
    _check_identity_actuation(plant)
    builder.Connect(idc.get_output_port_control(), plant.get_actuation_input_port())
    return builder.Build(), plant


def make_plant_only(arm: str) -> tuple[Diagram, MultibodyPlant]:
    """The arm alone, at zero actuation."""
    builder = DiagramBuilder()
    plant = MakeArmPlant(builder, arm)
    zero = builder.AddNamedSystem(
        "zero_torque", ConstantVectorSource(np.zeros(plant.num_actuators()))
    )
    builder.Connect(zero.get_output_port(), plant.get_actuation_input_port())
    return builder.Build(), plant


def _check_identity_actuation(plant: MultibodyPlant) -> None:
    B = plant.MakeActuationMatrix()
    if not np.array_equal(B, np.eye(B.shape[0])):
        raise ValueError("the bench arms must have actuators in velocity order")


def simulate_once(
    diagram: Diagram,
    plant: MultibodyPlant,
    q0: np.ndarray,
    v0: np.ndarray,
    duration: float,
    integrator: IntegratorSettings,
) -> tuple[dict, Simulator]:
    """Wall time of Initialize + AdvanceTo, steps and derivative evaluations."""
    simulator = Simulator(diagram)
    ApplySimulatorConfig(integrator.to_simulator_config(), simulator)
    plant_context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.SetPositions(plant_context, q0)
    plant.SetVelocities(plant_context, v0)
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    wall = time.perf_counter() - start
    stats = {
        "wall_s": wall,
        "steps": simulator.get_num_steps_taken(),
        "derivative_evaluations": (
            simulator.get_integrator().get_num_derivative_evaluations()
        ),
    }
    return stats, simulator


def bench_closed_loop(
    scenarios: dict[str, PreparedScenario],
    tables: dict[str, DesiredRegressorTable],
    duration: float,
    repetitions: int,
) -> list[dict]:
    rows = []
    for arm, prepared in scenarios.items():
        loop = build_loop(
            prepared, DESIGN, log_period=None, desired_regressor=tables[arm]
        )
        cases = {
            "this": (loop.diagram, loop.plant),
            "drake_idc": make_drake_idc_loop(arm, prepared.trajectory),
            "plant_only": make_plant_only(arm),
        }
        for integrator_name, integrator in INTEGRATORS.items():
            runs = {case: [] for case in cases}
            # Cases alternate within each repetition: machine load drifts and
            # should weigh on all of them alike. A run longer than LONG_RUN_S
            # is not repeated: its relative noise is already small.
            for _ in range(repetitions):
                if runs["this"] and runs["this"][0]["wall_s"] > LONG_RUN_S:
                    break
                for case, (diagram, plant) in cases.items():
                    stats, simulator = simulate_once(
                        diagram, plant, prepared.q0, prepared.v0, duration, integrator
                    )
                    runs[case].append(stats)
                    if case == "this":
                        error_ratio = _error_over_delta(loop, simulator)
            wall = {c: statistics.median(s["wall_s"] for s in runs[c]) for c in runs}
            row = {
                "arm": arm,
                "integrator": integrator_name,
                "scenario": prepared.scenario.name,
                "duration_s": duration,
                "repetitions": len(runs["this"]),
                "wall_s_this": wall["this"],
                "wall_s_drake_idc": wall["drake_idc"],
                "wall_s_plant_only": wall["plant_only"],
                "ratio_to_drake_idc": wall["this"] / wall["drake_idc"],
                "ratio_to_plant_only": wall["this"] / wall["plant_only"],
                "realtime_factor": duration / wall["this"],
                "realtime_factor_drake_idc": duration / wall["drake_idc"],
                "final_error_over_delta": error_ratio,
            }
            for case in cases:
                row[f"steps_{case}"] = runs[case][-1]["steps"]
                evaluations = runs[case][-1]["derivative_evaluations"]
                row[f"derivative_evaluations_{case}"] = evaluations
                row[f"us_per_derivative_{case}"] = wall[case] / evaluations * 1e6
            # (a)/(b) = (evaluations a / evaluations b) × (cost a / cost b):
            # how stiff the closed loop is, times what one evaluation costs.
            row["evaluations_ratio_to_drake_idc"] = (
                row["derivative_evaluations_this"]
                / row["derivative_evaluations_drake_idc"]
            )
            row["cost_per_evaluation_ratio_to_drake_idc"] = (
                row["us_per_derivative_this"] / row["us_per_derivative_drake_idc"]
            )
            rows.append(row)
    return rows


def _error_over_delta(loop, simulator: Simulator) -> float:
    """max |e_i|/Δ_i at the end of the run (≥ 1: it ended past the barrier).

    Only the end: a monitor at every step would cost (a) 5 to 30 % more
    (measured) and (b) has none.
    """
    controller = loop.controller
    context = controller.GetMyContextFromRoot(simulator.get_context())
    e = controller.GetOutputPort("tracking_error").Eval(context)
    return float(np.max(np.abs(e) / controller.design.Delta))


# --------------------------------------------------------------- regressor


def _per_call_us(function: Callable, arguments: list) -> float:
    start = time.perf_counter()
    for args in arguments:
        function(*args)
    return (time.perf_counter() - start) / len(arguments) * 1e6


def bench_regressor(
    scenarios: dict[str, PreparedScenario],
    tables: dict[str, DesiredRegressorTable],
    samples: int,
    repetitions: int,
) -> list[dict]:
    rows = []
    rng = np.random.default_rng(0)
    for arm, prepared in scenarios.items():
        plant = MakeArmPlant(DiagramBuilder(), arm)
        table = tables[arm]
        times = rng.uniform(0.0, table.duration, samples)
        states = [prepared.trajectory.Eval(t) for t in times]
        q, v, vd = (np.array([s[i] for s in states]) for i in range(3))

        full = JointTorqueRegressor(plant, base=False)
        base = JointTorqueRegressor(plant, base=True)
        batched_full = BatchedJointTorqueRegressor(full)
        batched_base = BatchedJointTorqueRegressor(base)
        variants = {
            "inverse_dynamics": partial(_per_call_us, _inverse_dynamics(plant), states),
            "autodiff_full": partial(_per_call_us, full.calc, states),
            "autodiff_base": partial(_per_call_us, base.calc, states),
            "batched_full": partial(_batch_us, batched_full, q, v, vd),
            "batched_base": partial(_batch_us, batched_base, q, v, vd),
            "table_lookup": partial(_per_call_us, table, [(t,) for t in times]),
        }
        num_parameters = {
            "autodiff_full": full.num_parameters,
            "batched_full": full.num_parameters,
            "table_lookup": table.shape[1],
        }
        if plant.num_velocities() == 2:
            paper = TwoLinkPaperRegressor(plant)
            variants["paper_closed_form"] = partial(_per_call_us, paper.calc, states)
            num_parameters["paper_closed_form"] = paper.num_parameters
        measured = {name: [] for name in variants}
        for _ in range(repetitions):
            for name, measure in variants.items():
                measured[name].append(measure())
        us = {name: statistics.median(values) for name, values in measured.items()}
        for name, value in us.items():
            rows.append(
                {
                    "arm": arm,
                    "variant": name,
                    "us_per_sample": value,
                    "ratio_to_inverse_dynamics": value / us["inverse_dynamics"],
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


def _batch_us(batched, q, v, vd) -> float:
    start = time.perf_counter()
    batched.calc(q, v, vd)
    return (time.perf_counter() - start) / len(q) * 1e6


# ----------------------------------------------------------------- Yd table


def scenario_regressor(prepared: PreparedScenario):
    """The regressor the scenario's controller uses (same columns)."""
    s = prepared.scenario
    return MakeRegressor(MakeArmPlant(DiagramBuilder(), s.arm), s.regressor)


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
            "autodiff_base_us": partial(_per_call_us, regressor.calc, states),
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


# ------------------------------------------------------------------ report


def _format(rows: list[dict], columns: list[tuple[str, str, str]]) -> str:
    """A fixed-width table of (key, header, format) columns."""
    cells = [[header for _, header, _ in columns]]
    cells += [[format(row[key], fmt) for key, _, fmt in columns] for row in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(columns))]
    lines = [
        "  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)) for row in cells
    ]
    return "\n".join(lines)


def format_report(report: dict) -> str:
    parts = [
        "closed loop (wall s; (a) this controller with the Yd table, "
        "(b) Drake InverseDynamicsController, (c) plant alone)",
        _format(
            report["closed_loop"],
            [
                ("arm", "arm", "s"),
                ("integrator", "integrator", "s"),
                ("wall_s_this", "(a) s", ".3f"),
                ("wall_s_drake_idc", "(b) s", ".3f"),
                ("wall_s_plant_only", "(c) s", ".3f"),
                ("ratio_to_drake_idc", "(a)/(b)", ".2f"),
                ("ratio_to_plant_only", "(a)/(c)", ".2f"),
                ("steps_this", "steps a", "d"),
                ("steps_drake_idc", "steps b", "d"),
                ("steps_plant_only", "steps c", "d"),
                ("derivative_evaluations_this", "derivs a", "d"),
                ("derivative_evaluations_drake_idc", "derivs b", "d"),
                ("derivative_evaluations_plant_only", "derivs c", "d"),
                ("us_per_derivative_this", "µs/deriv a", ".1f"),
                ("us_per_derivative_drake_idc", "µs/deriv b", ".1f"),
                ("us_per_derivative_plant_only", "µs/deriv c", ".1f"),
                ("evaluations_ratio_to_drake_idc", "derivs a/b", ".2f"),
                ("cost_per_evaluation_ratio_to_drake_idc", "µs a/b", ".2f"),
                ("realtime_factor", "RT (a)", ".2f"),
                ("final_error_over_delta", "|e|/Δ end", ".3f"),
            ],
        ),
        "(a)/(b) = derivs a/b × µs a/b. |e|/Δ end ≥ 1: run (a) ended past "
        "the barrier, its timing is not meaningful."
        if any(r["final_error_over_delta"] >= 1 for r in report["closed_loop"])
        else "(a)/(b) = derivs a/b × µs a/b.",
        "",
        "regressor (µs per sample, ratio to one inverse dynamics)",
        _format(
            report["regressor"],
            [
                ("arm", "arm", "s"),
                ("variant", "variant", "s"),
                ("p", "p", "d"),
                ("us_per_sample", "µs", ".2f"),
                ("ratio_to_inverse_dynamics", "ratio", ".2f"),
            ],
        ),
        "",
        "Yd table (10 s at 1 ms)",
        _format(
            report["yd_table"],
            [
                ("arm", "arm", "s"),
                ("regressor", "regressor", "s"),
                ("samples", "samples", "d"),
                ("seconds", "build s", ".3f"),
                ("megabytes", "MB", ".1f"),
            ],
        ),
    ]
    if "scaling" in report:
        rows = report["scaling"]
        parts += [
            "",
            "scaling (random revolute arms; µs per evaluation)",
            _format(
                rows,
                [
                    ("n", "n", "d"),
                    ("p", "p", "d"),
                    ("controller_eval_us", "controller", ".1f"),
                    ("table_lookup_us", "table", ".2f"),
                    ("autodiff_base_us", "autodiff", ".1f"),
                    ("batched_base_us", "batched", ".2f"),
                    ("inverse_dynamics_us", "inv. dyn.", ".2f"),
                    ("controller_over_inverse_dynamics", "ctrl/ID", ".2f"),
                ],
            ),
            "growth, cost ∝ n^c fitted over n: "
            + ", ".join(
                f"{key.removesuffix('_us')} c = {growth_exponent(rows, key):.2f}"
                for key in (
                    "controller_eval_us",
                    "table_lookup_us",
                    "autodiff_base_us",
                    "batched_base_us",
                    "inverse_dynamics_us",
                )
            ),
        ]
    return "\n".join(parts)


def run(quick: bool = False, scaling: bool = False) -> dict:
    """Runs the bench; returns the report (the JSON content)."""
    repetitions = 1 if quick else 3
    scenarios = bench_scenarios()
    yd_rows, tables = bench_yd_table(scenarios, repetitions)
    report = {
        "quick": quick,
        "closed_loop": bench_closed_loop(
            scenarios, tables, 0.2 if quick else 10.0, repetitions
        ),
        "regressor": bench_regressor(
            scenarios, tables, 50 if quick else 1000, repetitions
        ),
        "yd_table": yd_rows,
    }
    if scaling:
        report["scaling"] = bench_scaling(50 if quick else 1000, repetitions)
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m blf_drake.bench", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--json", type=Path, help="write the report as JSON here")
    parser.add_argument(
        "--quick", action="store_true", help="one repetition, short horizon"
    )
    parser.add_argument(
        "--scaling", action="store_true", help="also random arms of 2 to 14 joints"
    )
    args = parser.parse_args(argv)
    report = run(quick=args.quick, scaling=args.scaling)
    print(format_report(report))
    if args.json is not None:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
