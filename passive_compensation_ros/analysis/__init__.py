"""What a recorded run shows (ROS-free): metrics, the paper's figures, views, layouts."""
