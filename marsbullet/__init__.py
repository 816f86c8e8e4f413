"""marsbullet: multi-rover Mars exploration and dust-devil characterisation.

One mission brain (``marsbullet.brain``) drives two bodies: the paper's grid world
(``marsbullet.bodies.grid``) and a PyBullet physics world (``marsbullet.bodies.physics``).
"""

__version__ = "0.1.0"
