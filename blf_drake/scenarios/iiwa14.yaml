# The 7-dof KUKA LBR iiwa 14 (the project's own model, models/iiwa14.urdf,
# with its drives: reflected rotor inertia 1.16 to 3.38 kg·m² per joint),
# gravity acting, with the exact base-parameter regressor computed from the
# plant (55 base parameters: inertial, reflected inertia and damping) and rho
# estimated from the model.
#
# Why these gains: every design has the same gain at e = 0, Ke(0) = 200 I
# (tan k = 200, log k = 200 Δ² = 0.18, const k = 200). theta_hat(0) = 0, so
# at first nothing compensates gravity: as the trajectory ramps up, joint 2
# carries ~35 N·m of gravity load, more than a constant gain holds inside
# Δ = 0.03 rad. `const` leaves the bound on joint 2 (first at t ≈ 1.6 s, up
# to 1.26 Δ over the 5 s); the barrier designs raise their gain near the
# bound and stay inside (tan 0.80 Δ, log 0.83 Δ) while θ̂ learns.
# rho: auto must cover the gravity term G(q) − G(qd) with ρ1 alone when r is
# small, which gives ρ1 ≈ 61; the robust gain kn ρ1² + ρ2 stays near 34 with
# a small kn, and the theorem's condition λmin(Ke α) > 1/(4 kn) holds with
# room (400 > 83). With the drives the smallest eigenvalue of M(q) is
# 1.16 kg·m², so alpha = 2, Kr = 5 keep the loop far from stiff: about 6000
# error-controlled steps for 5 s, the 1 ms step limit.
arm: iiwa14
regressor: automatic_base
duration: 5.0
trajectory:
  kind: sine_ramp
  amplitude: [0.8, 0.5, 0.7, 0.6, 0.9, 0.7, 1.0]     # rad, inside the joint limits
  frequency: [0.7, 0.9, 1.1, 0.8, 1.3, 1.0, 1.5]     # rad/s, distinct per joint
  ramp: 0.3
initial_state:
  q: [0.01, -0.01, 0.01, -0.01, 0.01, -0.01, 0.01]   # |e(0)| = Δ/3 on every joint
  v: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
theta_hat0_scale: 0.0
controller:
  alpha: [2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
  Kr: [5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
  Delta: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  Gamma: [1.0]                   # one value: the same gain for all 55 parameters
  kn: 0.003                      # 1/(4 kn) = 83 < λmin(Ke(0) α) = 400
  rho: auto                      # sampled over |e_i| < Δ_i, |r| <= rho_r_max
  rho_r_max: 1.0
  rho_margin: 1.5
  designs:
    log: {k: [0.18, 0.18, 0.18, 0.18, 0.18, 0.18, 0.18]}
    tan: {k: [200.0, 200.0, 200.0, 200.0, 200.0, 200.0, 200.0]}
    const: {k: [200.0, 200.0, 200.0, 200.0, 200.0, 200.0, 200.0]}
