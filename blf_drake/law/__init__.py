"""The paper's math, in numpy only: nothing here knows Drake.

- :mod:`.barriers`: the tracking-error gain designs Ke(e) (log, tan and the
  constant baseline), each with its barrier term of V and the bound on |e_i|
  that V(0) certifies;
- :mod:`.control_law`: the filtered error r, the torque of eq. (18), the
  adaptation law θ̂' = Γ Ydᵀ r, β of eq. (32) and the theorem's gain
  condition.

Uses: numpy. Used by every other subpackage.
"""
