# The 7-dof Franka Emika Panda (the project's own model, models/panda.urdf,
# with its drives: reflected rotor inertia 0.21 to 0.61 kg·m² per joint),
# gravity acting, tracking about its home pose q = (0, −π/4, 0, −3π/4, 0,
# π/2, π/4): q4 = 0 is outside joint 4's range, so a trajectory about zero
# is refused (the model's joint limits are checked over the whole run).
# Exact base-parameter regressor from the plant, rho estimated from the
# model.
#
# Why these gains: as for the iiwa 14 (iiwa14.yaml), Ke(0) = 200 I in every
# design (tan k = 200, log k = 200 Δ² = 0.18, const k = 200), Δ = 0.03 rad,
# theta_hat(0) = 0. The home pose is bent, so gravity loads joint 4 from
# the first instant and nothing compensates it yet: `const` leaves the bound
# on joint 4 at t ≈ 0.07 s (up to 1.87 Δ over the 5 s) while log and tan
# raise their gain near the bound and stay inside (0.93 Δ, 0.89 Δ).
# rho: auto gives ρ1 ≈ 48, ρ2 ≈ 7.6; with kn = 0.003 the robust gain
# kn ρ1² + ρ2 is about 15 and λmin(Ke α) = 400 > 1/(4 kn) = 83.
# Peak torques stay within the effort limits (87 N·m on joints 1–4, 12 N·m
# on 5–7): the worst is joint 4's, about 0.6 of its limit (54 N·m, tan).
arm: panda
regressor: automatic_base
duration: 5.0
trajectory:
  kind: sine_ramp
  offset: [0.0, -0.7854, 0.0, -2.3562, 0.0, 1.5708, 0.7854]   # rad, home pose
  amplitude: [0.6, 0.4, 0.6, 0.5, 0.8, 0.6, 0.9]               # rad, inside the limits
  frequency: [0.7, 0.9, 1.1, 0.8, 1.3, 1.0, 1.5]               # rad/s, distinct per joint
  ramp: 0.3
initial_state:
  q: [0.01, -0.7954, 0.01, -2.3662, 0.01, 1.5608, 0.7954]      # |e(0)| = Δ/3 on every joint
  v: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
theta_hat0_scale: 0.0
controller:
  alpha: [2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
  Kr: [5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
  Delta: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  Gamma: [1.0]                   # one value: the same gain for all parameters
  kn: 0.003                      # 1/(4 kn) = 83 < λmin(Ke(0) α) = 400
  rho: auto                      # sampled over |e_i| < Δ_i, |r| <= rho_r_max
  rho_r_max: 1.0
  rho_margin: 1.5
  designs:
    log: {k: [0.18, 0.18, 0.18, 0.18, 0.18, 0.18, 0.18]}
    tan: {k: [200.0, 200.0, 200.0, 200.0, 200.0, 200.0, 200.0]}
    const: {k: [200.0, 200.0, 200.0, 200.0, 200.0, 200.0, 200.0]}
