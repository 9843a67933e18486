"""Small checks shared by the scenario checks: numbers, and Drake's or
the law's ValueErrors turned into ScenarioErrors."""

import math

from blf_drake.scenario.schema import ScenarioError


def checked(check, *args, **kwargs):
    """``check(*args, **kwargs)``, its ValueError raised as a ScenarioError."""
    try:
        return check(*args, **kwargs)
    except ValueError as error:
        raise ScenarioError(str(error)) from None


def finite_number(name: str, value: float, *, positive: bool = False) -> float:
    """``value`` as a float; refused (naming ``name``) unless finite (and > 0)."""
    if not math.isfinite(value):
        raise ScenarioError(f"{name} = {value}: must be finite (no NaN or infinity)")
    if positive and value <= 0:
        raise ScenarioError(f"{name} = {value}: must be > 0")
    return float(value)
