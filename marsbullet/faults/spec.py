"""The fault spec grammar (docs/faults.md).

::

    lose:ROBOT@TICK          robot ROBOT is lost before tick TICK runs (for good; its data too)
                             ROBOT: an id, or ``any`` (drawn from the faults stream);
                             TICK: an integer >= 1, or ``A-B`` (uniform in A..B, faults stream)
    dropout:P                every link check fails with probability P (i.i.d.)
    burst:P_BAD,P_GOOD       Gilbert-Elliott channel per link: at each check the link's state
                             first moves good->bad with P_BAD, bad->good with P_GOOD; down while bad
    base-down:T0-T1          the base station hears nobody during ticks T0..T1 (inclusive)
    stall:ROBOT@TICK+TICKS   physics body only: the wheels stop for TICKS ticks from tick TICK

Parsing is pure (no randomness): draws for ``any`` and ``A-B`` happen when the hook is built,
from the run's ``faults`` seed stream.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass

from marsbullet.core.errors import InputError

FIELD = "faults"
KINDS = ("lose", "dropout", "burst", "base-down", "stall")
GRAMMAR = (
    "lose:ROBOT@TICK (ROBOT an id or 'any', TICK an integer or A-B), dropout:P, "
    "burst:P_BAD,P_GOOD, base-down:T0-T1, stall:ROBOT@TICK+TICKS (physics body)"
)

_INT = r"(\d+)"
_NUM = r"([0-9]*\.?[0-9]+(?:[eE][-+]?\d+)?)"
_PATTERNS = {
    "lose": re.compile(rf"^(any|\d+)@{_INT}(?:-{_INT})?$"),
    "dropout": re.compile(rf"^{_NUM}$"),
    "burst": re.compile(rf"^{_NUM},{_NUM}$"),
    "base-down": re.compile(rf"^{_INT}-{_INT}$"),
    "stall": re.compile(rf"^{_INT}@{_INT}\+{_INT}$"),
}


@dataclass(frozen=True)
class FaultSpec:
    """One parsed fault. Unused fields are left at their defaults.

    ``robot`` is -1 for ``any``; a ``lose`` at a fixed tick has ``t0 == t1``.
    """

    kind: str
    text: str
    robot: int = -1
    t0: int = 0
    t1: int = 0
    p: float = 0.0  # dropout P, or burst P_BAD
    q: float = 0.0  # burst P_GOOD

    @property
    def duration(self) -> int:
        """Ticks a ``stall`` lasts (stored in ``t1``)."""
        return self.t1


def _bad(text: str, why: str, grammar: bool = False) -> InputError:
    hint = f"; expected {GRAMMAR}" if grammar else ""
    return InputError(FIELD, f"bad fault {text!r}: {why}{hint}")


def _probability(text: str, value: str, name: str) -> float:
    p = float(value)
    if not (math.isfinite(p) and 0.0 <= p <= 1.0):
        raise _bad(text, f"{name} must be a probability in [0, 1], got {value}")
    return p


def parse_fault(text: str, robots: int | None = None, body: str | None = None) -> FaultSpec:
    """Parse one spec; ``robots`` and ``body`` (when known) are checked too. InputError names
    ``faults``."""
    if not isinstance(text, str):
        raise InputError(FIELD, f"a fault spec must be a string, got {text!r}")
    kind, sep, arg = text.strip().partition(":")
    if not sep or kind not in KINDS:
        raise _bad(text, f"unknown fault kind {kind!r}", grammar=True)
    m = _PATTERNS[kind].match(arg.strip())
    if m is None:
        raise _bad(text, f"malformed {kind} arguments {arg!r}", grammar=True)
    g = m.groups()
    if kind == "dropout":
        return FaultSpec(kind, text, p=_probability(text, g[0], "P"))
    if kind == "burst":
        p_bad = _probability(text, g[0], "P_BAD")
        p_good = _probability(text, g[1], "P_GOOD")
        if p_bad > 0 and p_good == 0:
            raise _bad(text, "P_GOOD = 0 would keep a link down for good once it fails")
        return FaultSpec(kind, text, p=p_bad, q=p_good)
    if kind == "base-down":
        t0, t1 = int(g[0]), int(g[1])
        if not 1 <= t0 <= t1:
            raise _bad(text, f"need 1 <= T0 <= T1, got {t0}-{t1}")
        return FaultSpec(kind, text, t0=t0, t1=t1)
    robot = -1 if g[0] == "any" else int(g[0])
    if robots is not None and robot >= robots:
        raise _bad(text, f"robot {robot} does not exist (robots 0..{robots - 1})")
    if kind == "stall":
        if body is not None and body != "physics":
            raise _bad(text, "stall needs the physics body (--body physics)")
        t0, ticks = int(g[1]), int(g[2])
        if t0 < 1 or ticks < 1:
            raise _bad(text, "TICK and TICKS must be at least 1")
        return FaultSpec(kind, text, robot=robot, t0=t0, t1=ticks)
    t0 = int(g[1])
    t1 = t0 if g[2] is None else int(g[2])
    if not 1 <= t0 <= t1:
        raise _bad(text, f"need 1 <= TICK (and TICK <= the end of its range), got {arg!r}")
    return FaultSpec(kind, text, robot=robot, t0=t0, t1=t1)


def parse_faults(
    texts: Iterable[str], robots: int | None = None, body: str | None = None
) -> list[FaultSpec]:
    """Parse a schedule; at most one link model (``dropout`` or ``burst``) per run."""
    specs = [parse_fault(t, robots, body) for t in texts]
    links = [s.text for s in specs if s.kind in ("dropout", "burst")]
    if len(links) > 1:
        raise InputError(FIELD, f"at most one dropout or burst fault per run, got {links}")
    lost: dict[int, str] = {}
    for spec in specs:  # a robot is lost once: a second loss of it would be silently ignored
        if spec.kind == "lose" and spec.robot >= 0:
            if spec.robot in lost:
                raise InputError(
                    FIELD, f"robot {spec.robot} is lost twice ({lost[spec.robot]}, {spec.text})"
                )
            lost[spec.robot] = spec.text
    return specs
