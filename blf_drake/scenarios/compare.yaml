# The paper scenario (same arm, trajectory, initial state, bounds and adaptive
# gains) with the baselines a control engineer would try instead:
#
#   idc_exact    Drake's InverseDynamicsController (computed torque) with the
#                exact model: the best one can do knowing the arm.
#   idc_nominal  the same with the wrong model the adaptive designs start from.
#                theta_hat0_scale = 0 would be a massless model, so its model
#                is 0.5 x the true inertia and damping (the run says so).
#   slotine_li   Slotine-Li adaptive control, s = e' + Lambda e,
#                tau = Y(q, q', qr', qr'') theta_hat + K s; Lambda = alpha and
#                K = Kr + kn rho1^2 + rho2 = 16: the paper's gains on r
#                without the barrier term.
#   cbf_qp       idc_nominal's law filtered by an exponential control barrier
#                function QP on |e_i| <= cbf_margin * Delta_i, with the same
#                wrong model in the constraint.
#
# Computed-torque gains are accelerations: kp = 25 1/s^2, kd = 10 1/s is a
# critically damped error at 5 rad/s.
arm: two_link_direct_drive
regressor: paper
duration: 20.0
trajectory: {kind: sine_ramp, amplitude: [0.7, 1.2], frequency: 1.0, ramp: 0.3}
initial_state: {q: [0.05, -0.05], v: [0.0, 0.0]}
theta_hat0_scale: 0.0
controller:
  alpha: [2.0, 2.0]
  Kr: [1.0, 1.0]
  Delta: [0.1, 0.1]
  Gamma: [5.0, 1.0, 1.0, 5.0, 1.0]
  kn: 0.25
  rho1: [6.0, 0.0]
  rho2: [6.0, 0.0]
  designs:
    log: {k: [0.01, 0.01]}
    tan: {k: [1.0, 1.0]}
    const: {k: [1.0, 1.0]}
    idc_exact: {kp: [25.0, 25.0], kd: [10.0, 10.0]}
    idc_nominal: {kp: [25.0, 25.0], kd: [10.0, 10.0]}
    slotine_li: {Lambda: [2.0, 2.0], K: [16.0, 16.0]}
    cbf_qp: {kp: [25.0, 25.0], kd: [10.0, 10.0], cbf_poles: [15.0, 15.0], cbf_margin: 0.5}
# `python -m blf_drake sweep compare --runs N`: every run draws its initial
# error and its wrong model (theta_hat(0), and the model of idc_nominal and
# cbf_qp, = scale x the truth).
sweep:
  initial_error: 0.6                 # e_i(0) uniform in +-0.6 Delta_i
  theta_hat0_scale: [0.25, 1.0]
