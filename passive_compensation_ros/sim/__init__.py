"""The simulated robot (ROS-free): integration, plants, sensors, the lockstep channel."""
