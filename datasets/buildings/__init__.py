"""Real buildings: ROS occupancy maps with room segmentations, simulated on (issue 13)."""
