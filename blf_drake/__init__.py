"""blf_drake: barrier-Lyapunov position-constrained adaptive control on Drake.

The controller of Gul, Zergeroglu, Tatlicioglu and Kilinc, "Desired Model
Compensation based Position Constrained Control of Robotic Manipulators":
a desired-compensation adaptive law whose tracking-error gain Ke(e) comes
from a barrier Lyapunov function, so that every joint error stays inside a
user-chosen bound |e_i(t)| < Δ_i while converging to zero.
"""

__version__ = "0.1.0"
