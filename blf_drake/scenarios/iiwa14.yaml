# The 7-dof KUKA LBR iiwa 14 (the project's own model, models/iiwa14.urdf),
# gravity acting, with the exact base-parameter regressor computed from the
# plant (50 base parameters: 43 inertial, 7 damping) and rho estimated from
# the model.
#
# Why these gains: every design has the same gain at e = 0, Ke(0) = 100 I
# (tan k = 100, log k = 100 Δ² = 0.25, const k = 100). theta_hat(0) = 0, so
# at first nothing compensates gravity: as the trajectory ramps up, joint 2
# carries ~30 N·m of gravity load, more than Ke(0) Δ = 5 N·m plus the damping
# terms can hold inside Δ = 0.05 rad with a constant gain. `const` leaves the
# bound on joint 2 (about t = 1.8 s); the barrier designs raise their gain near
# the bound and stay inside while θ̂ learns. alpha = Kr = 1 keep the robust
# gain kn ρ1² + ρ2 near 20: ρ2 grows with α λmax(M), and the smallest
# eigenvalue of M is 1e-3 kg·m² (joint 7), so larger gains make the closed
# loop stiff and the error-controlled integrator slow.
arm: iiwa14
regressor: automatic_base
duration: 5.0
trajectory:
  kind: sine_ramp
  amplitude: [0.8, 0.5, 0.7, 0.6, 0.9, 0.7, 1.0]     # rad, inside the joint limits
  frequency: [0.7, 0.9, 1.1, 0.8, 1.3, 1.0, 1.5]     # rad/s, distinct per joint
  ramp: 0.3
initial_state:
  q: [0.02, -0.02, 0.02, -0.02, 0.02, -0.02, 0.02]   # e(0) = 0.4 Δ on every joint
  v: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
theta_hat0_scale: 0.0
controller:
  alpha: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  Kr: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  Delta: [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05]
  Gamma: [1.0]                   # one value: the same gain for all 50 parameters
  kn: 0.002                      # 1/(4 kn) = 125 < λmin(Ke(0) α) = 400
  rho: auto                      # sampled over |e_i| < Δ_i, |r| <= rho_r_max
  rho_r_max: 1.0
  rho_margin: 1.5
  designs:
    log: {k: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]}
    tan: {k: [400.0, 400.0, 400.0, 400.0, 400.0, 400.0, 400.0]}
    const: {k: [400.0, 400.0, 400.0, 400.0, 400.0, 400.0, 400.0]}
