"""The ``hardware:`` section of a scenario checked (its values on their own;
the robot's joint count against the arm is checked where a hardware run is
set up, :mod:`blf_drake.hardware.setup`)."""

from pathlib import Path

from blf_drake.scenario.schema import (
    GRAVITY_POLICIES,
    ROBOTS,
    HardwareConfig,
    ScenarioError,
)


def check_hardware(hardware: HardwareConfig, folder: str = ".") -> None:
    """Refuses an unknown ``robot`` or ``gravity``, or a ``robot_model``
    that is not a file (relative to the scenario's ``folder``)."""
    if hardware.robot not in ("", *ROBOTS):
        raise ScenarioError(
            f"hardware.robot = '{hardware.robot}': choose one of {', '.join(ROBOTS)}"
        )
    if hardware.gravity not in GRAVITY_POLICIES:
        raise ScenarioError(
            f"hardware.gravity = '{hardware.gravity}': choose one of "
            f"{', '.join(GRAVITY_POLICIES)}"
        )
    if hardware.robot_model and not robot_model_path(hardware, folder).is_file():
        raise ScenarioError(
            f"hardware.robot_model = '{hardware.robot_model}': no such file"
        )


def robot_model_path(hardware: HardwareConfig, folder: str = ".") -> Path:
    """``robot_model`` as a path (relative ones start at ``folder``)."""
    return Path(folder) / hardware.robot_model
