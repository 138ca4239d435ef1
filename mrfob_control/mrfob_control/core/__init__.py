"""ROS-free force control: PD, MR-FOB, baselines, reference profiles, passivity."""
