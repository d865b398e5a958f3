"""The thesis examples end to end: grasp examples and their reports, gripper designs, and the
humanoid studies (push, slope, contact-force controllability) with their reports."""
