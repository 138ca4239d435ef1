# Paper Fig. 4(a): energy balance eps_frc = E_frc - E_MR-FOB (eqs. 19-20) with J_r = 0.9 J_m
# (passivity condition J_r >= J_m violated). Units: SI (s, N m, rad, kg m^2); omega_* in rad/s.
name: fig4a
title: 'Fig. 4(a): energy balance, J_r = 0.9 J_m'
figure: fig4
duration: 15.0          # s; the chirp reaches 15 Hz at 15 s (paper)
plant_dt: 1.0e-4        # s; fixed-step RK4 (paper Section IV)
# The paper does not give the controller rate of its Simulink runs. Chosen: 10 kHz, i.e. the
# controller is discretised at the RK4 step, the closest a sampled controller gets to the
# continuous-time Simulink diagram (and omega_q T = 0.063 keeps the discretisation benign).
controller_rate: 10000.0  # Hz
coupling: monolithic
velocity: given          # simulation: the controller reads the true theta_dot
actuator: {J_m: 0.14, k: 58.0}           # Table I
friction: {model: lugre, preset: simulation}   # eq. (18), Table I simulation column
environment:
  # J_e = 1 kg m^2, k_e = 1000 N m/rad (paper). Damping not given: chosen critically damped
  # (zeta = 1, d_e = 63.2 N m s/rad), the convention the paper states for its other
  # simulated environment (Fig. 5); any passive choice keeps the environment port passive.
  - {t: 0.0, J_e: 1.0, k_e: 1000.0, zeta: 1.0}
reference:
  # Linear sweep 0 -> 15 Hz at 15 s (paper). Amplitude not given: chosen 1 N m, about twice
  # the stiction level f_s = 0.5 N m, so the motor both sticks and slides during the sweep.
  {kind: chirp, offset: 0.0, amplitude: 1.0, frequency: 0.0, frequency_end: 15.0, t_end: 15.0}
pd: {P: 5.0, D: 0.1, omega_d: 628.3185307179586}   # Table I; derivative filter 100 Hz (rad/s)
controllers:
  - {label: 'PD + MR-FOB, J_r = 0.9 J_m', compensation: mrfob, J_r: 0.126, f_r: 0.0,
     omega_q: 628.3185307179586}        # omega_q = 2 pi 100 rad/s (Table I: 100 Hz)
metrics: {step: false}
