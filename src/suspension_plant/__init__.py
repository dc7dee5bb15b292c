"""7-DOF car on four pneumohydraulic struts: the plant of the SIL bench (no ROS import)."""
