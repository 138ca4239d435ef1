# Passivity preset: Table I, simulation column (paper Section IV). SI units; omega_* in rad/s.
# Use: ros2 run mrfob_tools passivity --preset simulation [--rate_hz 10000]
name: simulation
description: 'Table I simulation column; J_r = 1.1 J_m (Fig. 4(b), Fig. 5)'
J_m: 0.14                   # actuator inertia [kg m^2]
k: 58.0                     # series stiffness [N m/rad]
J_r: 0.154                  # reference inertia [kg m^2] = 1.1 J_m (Fig. 4(a) uses 0.9 J_m)
f_r: 0.0                    # reference viscous friction [N m s/rad]: full compensation
omega_q: 628.3185307179586  # MR-FOB cut-off [rad/s] = 2 pi 100 (Table I: 100 Hz)
f_m: 0.01                   # actuator viscous friction [N m s/rad] (Lemma 4 rows)
P: 5.0                      # PD proportional gain [-]
D: 0.1                      # PD derivative gain [s]
omega_d: 628.3185307179586  # PD derivative filter [rad/s] (core default, 100 Hz)
# The paper's simulations are continuous-time (Simulink, RK 1e-4 s): no rate by default.
# The scenario files run the controller at 10 kHz; pass --rate_hz 10000 for that loop.
rate_hz: null
delay: false
