"""Names and choices of the arm's interfaces, importable without numpy (the CLI's parser)."""

JOINT_NAMES = ("joint1", "joint2", "joint3", "joint4")
JOINT_UNITS = ("rad", "rad", "m", "rad")
ELBOWS = ("right", "left", "")  # IK branches: q2 > 0, q2 < 0, the one nearest a seed
IK_METHODS = ("geometric", "algebraic")
MODES = ("simultaneous", "sequential")  # how a move's joints take turns
