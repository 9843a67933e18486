arm: two_link_direct_drive      # a model name from models/, or a path to a URDF/SDF file
regressor: paper                # 'paper': the closed form above (two-link arm only)
duration: 20.0
trajectory: {kind: sine_ramp, amplitude: [0.7, 1.2], frequency: 1.0, ramp: 0.3}
initial_state: {q: [0.05, -0.05], v: [0.0, 0.0]}
theta_hat0_scale: 0.0           # theta_hat(0) = scale * true theta
controller:
  alpha: [2.0, 2.0]
  Kr: [1.0, 1.0]
  Delta: [0.1, 0.1]
  Gamma: [5.0, 1.0, 1.0, 5.0, 1.0]
  kn: 0.25
  rho1: [6.0, 0.0]              # [c0, c1]: rho(s) = c0 + c1 s, s = |e|
  rho2: [6.0, 0.0]
  designs:                      # each listed design is simulated; k per design
    log: {k: [0.01, 0.01]}
    tan: {k: [1.0, 1.0]}
    const: {k: [1.0, 1.0]}
