"""Electrostatic fields of dust devils, behind one small interface (:class:`Field`)."""

from marsbullet.fields.base import Field

__all__ = ["Field"]
