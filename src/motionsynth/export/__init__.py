"""Writers for other tools: BVH (with inverse kinematics) and CSV."""
