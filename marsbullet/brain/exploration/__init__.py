"""Communication-constrained exploration (paper Section III-A), body-agnostic.

The brain decides; a body (grid or physics) moves the robots and reports what they see and
which links are up. See :class:`~marsbullet.brain.exploration.mission.ExplorationBrain`.
"""
