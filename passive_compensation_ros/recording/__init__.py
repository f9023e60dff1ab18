"""Recordings (ROS-free): the MCAP writer and reader, runs, /tf, CDR coding."""
