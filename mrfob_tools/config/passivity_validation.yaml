# Passivity preset: Table I, validation column (paper Section V, experiments). SI units;
# omega_* in rad/s. Use: ros2 run mrfob_tools passivity --preset validation
name: validation
description: 'Table I validation column; J_r = 1.1 J_m, f_r = 0, 2 kHz controller (Section V-A)'
J_m: 0.14                   # actuator inertia [kg m^2]
k: 58.0                     # series stiffness [N m/rad]
J_r: 0.154                  # reference inertia [kg m^2] = 1.1 J_m
f_r: 0.0                    # reference viscous friction [N m s/rad] (Fig. 7(d): f_r = f_m)
omega_q: 125.66370614359172 # MR-FOB cut-off [rad/s] = 2 pi 20 (Table I: 20 Hz)
f_m: 0.26                   # identified actuator viscous friction [N m s/rad] (Lemma 4 rows)
P: 5.0                      # PD proportional gain [-]
D: 0.1                      # PD derivative gain [s]
omega_d: 628.3185307179586  # PD derivative filter [rad/s] (core default, 100 Hz)
rate_hz: 2000.0             # controller rate [Hz] (Nucleo F446RE, 2,000 Hz)
delay: false                # set true for one sample of computation delay
