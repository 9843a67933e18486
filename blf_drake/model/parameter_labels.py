"""What each entry of θ is, in words and units, for figure legends and
titles: the paper's p1, p2, p3, fd1, fd2 of the two-link arm, and the exact
regressor's parameters by kind (m [kg], m c [kg·m], I [kg·m²], damping,
reflected inertia). No matplotlib here."""

from __future__ import annotations

import re
from collections.abc import Collection, Sequence

from pydrake.multibody.plant import MultibodyPlant

#: θ of the paper's two-link regressor (TwoLinkPaperRegressor):
#: M(q) = [[p1 + 2 p3 cos q2, p2 + p3 cos q2], [p2 + p3 cos q2, p2]],
#: Fd = diag(fd1, fd2). Name: (what it is, unit).
PAPER_PARAMETERS = {
    "p1": ("= m1 lc1² + m2 (l1² + lc2²) + I1 + I2", "kg·m²"),
    "p2": ("= m2 lc2² + I2", "kg·m²"),
    "p3": ("= m2 l1 lc2", "kg·m²"),
    "fd1": ("viscous friction of joint 1", "N·m·s/rad"),
    "fd2": ("viscous friction of joint 2", "N·m·s/rad"),
}


_PAPER_NOTE = (
    "m_i: mass of link i, I_i: its inertia about its centre of mass (axis z), "
    "lc_i: joint i to that centre, l1: joint 1 to joint 2; p1 also holds "
    "joint 1's reflected rotor inertia, if any"
)


#: Units of the exact regressor's parameters by kind (revolute, prismatic):
#: per body m, m c (first moments) and the inertia about the body origin;
#: per joint its damping and its actuators' reflected inertia.
_KIND_UNITS = {
    "m": ("kg", "kg"),
    **{f"mc{axis}": ("kg·m", "kg·m") for axis in "xyz"},
    **{f"I{axes}": ("kg·m²", "kg·m²") for axes in ("xx", "yy", "zz", "xy", "xz", "yz")},
    "damping": ("N·m·s/rad", "N·s/m"),
    "reflected_inertia": ("kg·m²", "kg"),
}


_FULL_NOTE = (
    "per link (about its frame's origin): m, m c (first moments), I; per joint: "
    "viscous damping and reflected rotor inertia"
)


_BASE_NOTE = (
    "base parameters: each a combination θ_I + Σ β θ_D of the full ones, in the "
    "unit of its first term (the β carry the lengths); the regressor's "
    "parameter_names give each in full"
)


def parameter_description(
    name: str, prismatic_joints: Collection[str] = ()
) -> tuple[str, str, str]:
    """(short name, what it is, unit) of a θ entry named as a regressor names it.

    The paper's p1, p2, p3, fd1, fd2 (:data:`PAPER_PARAMETERS`); an exact
    regressor's ``body.m``, ``body.mcx``, ``body.Ixx``, ``joint.damping``,
    ``joint.reflected_inertia`` (the latter two per unit of a prismatic
    joint if named in ``prismatic_joints``); a base parameter, a combination
    of those, is shortened to its first term and the number of others, in
    that term's unit. Unknown names come back with "" for what and unit.
    """
    if name in PAPER_PARAMETERS:
        what, unit = PAPER_PARAMETERS[name]
        return name, what, unit
    terms = re.split(r" [+-] ", name)
    first = terms[0]
    owner, _, kind = first.rpartition(".")
    units = _KIND_UNITS.get(kind)
    if units is None:
        return name, "", ""
    others = len(terms) - 1
    short = f"{first} + {others} term{'s' * (others > 1)}" if others else first
    return short, "", units[1] if owner in prismatic_joints else units[0]


def prismatic_joints(plant: MultibodyPlant | None) -> set[str]:
    if plant is None:
        return set()
    names = set()
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.type_name() == "prismatic":
            model = plant.GetModelInstanceName(joint.model_instance())
            names |= {joint.name(), f"{model}::{joint.name()}"}
    return names


def parameter_note(names: Sequence[str]) -> str:
    if all(name in PAPER_PARAMETERS for name in names):
        return _PAPER_NOTE
    if any(re.search(r" [+-] ", name) for name in names):
        return _BASE_NOTE
    if any(parameter_description(name)[2] for name in names):
        return _FULL_NOTE
    return ""
