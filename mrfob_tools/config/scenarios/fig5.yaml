# Paper Fig. 5: torque tracking on a soft critically damped environment, PD vs PD + MR-FOB
# (J_r = 1.1 J_m, f_r = 0). Units: SI; omega_* in rad/s.
name: fig5
title: 'Fig. 5: tracking accuracy, PD vs PD + MR-FOB'
figure: fig5
duration: 10.0          # s; five periods of the sine (the paper's time axis is not readable)
plant_dt: 1.0e-4        # s; RK4 (paper)
# Controller rate not given by the paper: 10 kHz = RK4 step, as for Fig. 4 (closest to the
# continuous-time Simulink model).
controller_rate: 10000.0  # Hz
coupling: monolithic
velocity: given
actuator: {J_m: 0.14, k: 58.0}                 # Table I
friction: {model: lugre, preset: simulation}   # eq. (18), Table I simulation column
environment:
  - {t: 0.0, J_e: 0.01, k_e: 10.0, zeta: 1.0}  # paper: soft, critically damped
reference:
  # "Low-frequency sinusoidal profile": amplitude and frequency not given. Chosen 0.5 Hz (low,
  # so that velocities stay in the Stribeck/stiction range where friction dominates) and
  # 0.5 N m, equal to the stiction level f_s, so that PD alone visibly sticks at each reversal.
  # Chosen before running, not tuned to the paper's RMSE values.
  {kind: sine, offset: 0.0, amplitude: 0.5, frequency: 0.5}
pd: {P: 5.0, D: 0.1, omega_d: 628.3185307179586}   # Table I; derivative filter 100 Hz
controllers:
  - {label: PD, compensation: none, paper_rmse: 0.071}
  - {label: PD + MR-FOB, compensation: mrfob, J_r: 0.154, f_r: 0.0,
     omega_q: 628.3185307179586, paper_rmse: 0.02}   # J_r = 1.1 J_m; omega_q = 2 pi 100
metrics: {step: false}
