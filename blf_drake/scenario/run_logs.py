"""A run of a scenario as a run log (:mod:`blf_drake.model.run_log`): what
``run --log`` writes and what ``identify`` reads."""

from blf_drake.model.run_log import RunLog
from blf_drake.scenario.prepared import PreparedScenario
from blf_drake.systems.simulation import SimulationResult


def simulation_run_log(
    prepared: PreparedScenario, design: str, result: SimulationResult
) -> tuple[RunLog, str]:
    """The run log of one design's run, and which q, v it holds.

    τ is the applied torque: what the plant's actuation input received, the
    controller's output after the faults' torque limit (the loop logs the
    saturated τ, :mod:`blf_drake.systems.faults`). q, v are the plant's
    true state, except under measurement noise for the paper's designs,
    whose logged e and r are at the state the controller read: there they
    are that measured state, q̃ = qd − e, ṽ = qd' − (r − α e), what a robot
    would log.
    """
    q, v, state = result.q, result.v, "true"
    measured = (
        prepared.faults.noisy
        and design in prepared.designs
        and result.e is not None
        and result.r is not None
    )
    if measured:
        e, r = result.e, result.r
        q = result.qd - e
        v = result.qd_dot - (r - prepared.gains.alpha * e)
        state = "measured"
    if result.tau is None:
        raise ValueError(f"the run of {design} logged no τ")
    log = RunLog.ForPlant(
        prepared.plant, result.t, q, v, result.tau, "applied", "simulation"
    )
    return log, state
