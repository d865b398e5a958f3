"""What a system can do, from its numbers or its derived form: verification against the dense
solve, manipulation tasks and grasp classes, the complete taxonomy, manipulability ellipsoids,
adaptive-against-soft synergies, the grasp/humanoid coincidence, contact-force optimization."""
