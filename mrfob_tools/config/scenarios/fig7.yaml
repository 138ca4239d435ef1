# Paper Fig. 7 (experiment) reproduced in simulation: square-wave torque reference, soft then
# stiff environment, PD / PD + model-based / PD + MR-FOB f_r = 0 / PD + MR-FOB f_r = f_m.
# Units: SI; omega_* in rad/s.
name: fig7
title: 'Fig. 7 in simulation: soft then stiff environment'
figure: fig7
duration: 30.0          # s; soft 0-15 s, stiff 15-30 s (paper)
plant_dt: 1.0e-4        # s; RK4 step, as in the paper's simulations
controller_rate: 2000.0   # Hz (paper Section V: 2,000 Hz)
coupling: monolithic
velocity: given          # simulation truth; set 'estimated' to differentiate the encoder angle
actuator: {J_m: 0.14, k: 58.0}                  # Table I
# Static friction of eq. (21), Table I validation column; stick handling: see friction.py.
friction: {model: stribeck, preset: validation}
environment:
  - {t: 0.0, J_e: 0.001, k_e: 5.0, zeta: 1.0}   # paper: soft, critically damped
  # Stiff environment J_e = 1 kg m^2, k_e = 100 N m/rad (paper); damping not given: chosen
  # critically damped as well (zeta = 1, d_e = 20 N m s/rad), the same rendering rule the VEA
  # uses for the soft environment.
  - {t: 15.0, J_e: 1.0, k_e: 100.0, zeta: 1.0}
reference: {kind: square, offset: 0.6, amplitude: 0.2, frequency: 0.2}   # paper Section V-B
pd: {P: 5.0, D: 0.1, omega_d: 628.3185307179586}   # Table I; derivative filter 100 Hz
controllers:
  - {label: PD, compensation: none}
  - {label: PD + model-based, compensation: model, model_preset: validation}
  - {label: 'PD + MR-FOB, f_r = 0', compensation: mrfob, J_r: 0.154, f_r: 0.0,
     omega_q: 125.66370614359172}     # J_r = 1.1 J_m; omega_q = 2 pi 20 rad/s (Table I)
  - {label: 'PD + MR-FOB, f_r = f_m', compensation: mrfob, J_r: 0.154, f_r: 0.26,
     omega_q: 125.66370614359172}     # f_r = f_m = 0.26 N m s/rad (Table I validation)
metrics:
  step: true
  windows:
    - {name: soft, t0: 0.0, t1: 15.0}
    - {name: stiff, t0: 15.0, t1: 30.0}
  settle_band: 0.05       # settling band: 5 % of the step size
  steady_fraction: 0.2    # steady-state error: mean over the last 20 % of each step
  min_segment: 0.1        # s; ignore reference segments shorter than this (sgn(0) samples)
# Split couplings compared with the monolithic RK4 (RMSE of tau_e), see integrator.py.
compare_couplings: [split_hold, split_extrapolate, split_torque]
