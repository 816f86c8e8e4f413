"""Electrostatic fields of dust devils, behind one small interface (:class:`Field`).

Concrete models: :class:`PaperField` (the paper's S/r^2, capped) and :class:`ImageChargeField`
(charge at height H over conducting ground), both summing :class:`DustDevil` objects that may
move and have lifetimes; :class:`FieldMill` is the sensor model both bodies read them through;
:class:`DevilPlacement` is the user-facing spec a run places a devil with.
"""

from marsbullet.fields.base import Field, GradientField
from marsbullet.fields.dustdevil import (
    FIELD_KINDS,
    MARS_BREAKDOWN_V_PER_M,
    DustDevil,
    DustDevilField,
    ImageChargeField,
    PaperField,
    make_field,
)
from marsbullet.fields.mill import FieldMill
from marsbullet.fields.placement import DevilPlacement

__all__ = [
    "FIELD_KINDS",
    "MARS_BREAKDOWN_V_PER_M",
    "DevilPlacement",
    "DustDevil",
    "DustDevilField",
    "Field",
    "FieldMill",
    "GradientField",
    "ImageChargeField",
    "PaperField",
    "make_field",
]
