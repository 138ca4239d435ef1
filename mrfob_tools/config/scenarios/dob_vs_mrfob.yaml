# Baseline comparison the paper argues in Section III-A (not a paper figure): the Fig. 7
# simulation with the MR-FOB (input tau_m - tau_e) against a conventional DOB (nominal inertia
# J_n = J_m, input tau_m only), which rejects the environment torque together with friction.
# Units: SI; omega_* in rad/s.
name: dob_vs_mrfob
title: 'MR-FOB vs conventional DOB (Fig. 7 setting)'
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
  - {label: 'PD + MR-FOB, f_r = 0', compensation: mrfob, J_r: 0.154, f_r: 0.0,
     omega_q: 125.66370614359172}     # J_r = 1.1 J_m; omega_q = 2 pi 20 rad/s
  - {label: 'PD + DOB, J_n = J_m', compensation: dob, J_r: 0.14,
     omega_q: 125.66370614359172}     # J_r field = DOB nominal inertia J_n; same filter
metrics:
  step: true
  windows:
    - {name: soft, t0: 0.0, t1: 15.0}
    - {name: stiff, t0: 15.0, t1: 30.0}
  settle_band: 0.05       # settling band: 5 % of the step size
  steady_fraction: 0.2    # steady-state error: mean over the last 20 % of each step
  min_segment: 0.1        # s; ignore reference segments shorter than this (sgn(0) samples)
