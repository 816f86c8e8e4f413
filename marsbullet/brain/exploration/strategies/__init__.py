"""Communication strategies of the exploration brain, chosen by name (docs/strategies.md).

Built in: ``base`` (every transfer at the base station), ``rendezvous`` (pairwise meetings),
``none`` (no transfers) and ``relay`` (relays ferry the explorers' data to the base). A
package adds one with :func:`register_strategy`, or - so that sweep workers in fresh processes
find it too - with an entry point in the group ``marsbullet.strategies`` naming its
:class:`Strategy` subclass::

    [project.entry-points."marsbullet.strategies"]
    pairs = "mypackage.pairs:Pairs"
"""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import Any

from marsbullet.brain.exploration.strategies.base import BaseStation
from marsbullet.brain.exploration.strategies.interface import Strategy
from marsbullet.brain.exploration.strategies.none import NoTransfers
from marsbullet.brain.exploration.strategies.relay import Relay
from marsbullet.brain.exploration.strategies.rendezvous import Rendezvous

GROUP = "marsbullet.strategies"
BUILT_IN: tuple[type[Strategy], ...] = (BaseStation, Rendezvous, NoTransfers, Relay)
_registry: dict[str, type[Strategy]] = {cls.name: cls for cls in BUILT_IN}
_loaded_entry_points = False

__all__ = [
    "GROUP",
    "BaseStation",
    "NoTransfers",
    "Relay",
    "Rendezvous",
    "Strategy",
    "get_strategy",
    "options_of",
    "register_strategy",
    "strategy_names",
    "unregister_strategy",
]


def register_strategy(cls: type[Strategy], replace: bool = False) -> type[Strategy]:
    """Make ``cls`` available by ``cls.name`` (usable as a class decorator). A built-in name,
    or a name already taken (unless ``replace``), is refused."""
    if not (isinstance(cls, type) and issubclass(cls, Strategy)):
        raise TypeError(f"{cls!r} is not a Strategy subclass")
    name = cls.name
    if not (isinstance(name, str) and name.isidentifier()):
        raise ValueError(f"a strategy's name must be an identifier, got {name!r}")
    if name in {c.name for c in BUILT_IN}:
        raise ValueError(f"strategy {name!r} is built in")
    if name in _registry and _registry[name] is not cls and not replace:
        raise ValueError(f"strategy {name!r} is registered already")
    _registry[name] = cls
    return cls


def unregister_strategy(name: str) -> None:
    """Remove a strategy a package registered (built-ins stay)."""
    if name not in {c.name for c in BUILT_IN}:
        _registry.pop(name, None)


def _load_entry_points() -> None:
    global _loaded_entry_points
    if _loaded_entry_points:
        return
    _loaded_entry_points = True
    for ep in entry_points(group=GROUP):
        if ep.name in _registry:
            continue
        cls = ep.load()
        if isinstance(cls, type) and issubclass(cls, Strategy) and cls.name == ep.name:
            _registry[ep.name] = cls


def strategy_names() -> list[str]:
    """Every strategy a run can name: the built-ins first, then the others by name."""
    _load_entry_points()
    built = [c.name for c in BUILT_IN]
    return built + sorted(n for n in _registry if n not in built)


def get_strategy(name: str) -> type[Strategy]:
    """The strategy registered as ``name`` (KeyError naming the known ones)."""
    if name not in _registry:
        _load_entry_points()
    try:
        return _registry[name]
    except KeyError:
        known = ", ".join(strategy_names())
        raise KeyError(f"unknown strategy {name!r} (known: {known})") from None


def options_of(name: str, given: dict[str, Any] | None) -> Any:
    """``given`` validated by strategy ``name``'s ``Options`` model (None: it has none; then
    ``given`` must be empty). Raises ValueError naming what is wrong."""
    cls = get_strategy(name)
    given = dict(given or {})
    if cls.Options is None:
        if given:
            raise ValueError(f"strategy {name} takes no options, got {sorted(given)}")
        return None
    from pydantic import ValidationError

    try:
        return cls.Options(**given)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(x) for x in err.get("loc", ())) or "options"
        raise ValueError(f"{where}: {err.get('msg', exc)}") from None
