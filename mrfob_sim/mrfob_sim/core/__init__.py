"""ROS-free physics of the simulated series-elastic actuator and its environment."""
