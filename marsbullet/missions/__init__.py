"""Missions: a run command each, wiring terrain, brain, body and recorder together.

Each mission module exposes ``Params`` and ``run(params, seed)`` (see :mod:`marsbullet.runs`).
"""
