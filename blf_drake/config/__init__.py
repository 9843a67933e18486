"""Scenario files: the schema (a contract) and loading.

A scenario is YAML loaded into the dataclasses of :mod:`.schema` with Drake's
``yaml_load_typed``; unknown keys are errors. Shipped scenarios live in the
package (``blf_drake/scenarios``) and are found by name (``paper``) or by
path. :func:`load_scenario` reads the file's bytes (UTF-8 text only);
:func:`parse_scenario` checks the YAML (its syntax errors keep their line and
column; a key given twice in one mapping is refused, where YAML would keep
the last one silently), then keys and shapes; :func:`check_types` checks a
Scenario built in Python the same way. The values are checked against the
arm by :func:`blf_drake.scenario.prepare`. Errors are :class:`ScenarioError`
(a ``ValueError``), naming the field and its value.
"""

from blf_drake.config.loading import (
    decode_text,
    find_scenario,
    load_scenario,
    parse_scenario,
    shipped_scenarios,
)
from blf_drake.config.schema import (
    DEFAULT_MAX_LOG_MEGABYTES,
    DESIGN_KEYS,
    DESIRED_REGRESSORS,
    DIRECTIVE_KEYS,
    NOMINAL_FALLBACK_SCALE,
    REGRESSORS,
    SCALAR_OR_LIST,
    TRAJECTORY_KINDS,
    ControllerConfig,
    DesignConfig,
    FaultsConfig,
    InitialStateConfig,
    PayloadConfig,
    Scenario,
    ScenarioError,
    SimulatorSettingsConfig,
    SweepConfig,
    TrajectoryConfig,
)
from blf_drake.config.shape import (
    check_types,
    yaml_fields,
)

__all__ = [
    "DEFAULT_MAX_LOG_MEGABYTES",
    "DESIGN_KEYS",
    "DESIRED_REGRESSORS",
    "DIRECTIVE_KEYS",
    "NOMINAL_FALLBACK_SCALE",
    "REGRESSORS",
    "SCALAR_OR_LIST",
    "TRAJECTORY_KINDS",
    "ControllerConfig",
    "DesignConfig",
    "FaultsConfig",
    "InitialStateConfig",
    "PayloadConfig",
    "Scenario",
    "ScenarioError",
    "SimulatorSettingsConfig",
    "SweepConfig",
    "TrajectoryConfig",
    "check_types",
    "decode_text",
    "find_scenario",
    "load_scenario",
    "parse_scenario",
    "shipped_scenarios",
    "yaml_fields",
]
