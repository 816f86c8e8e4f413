"""One resolver for shipped assets (URDFs, canonical terrain maps).

In an installed wheel the assets live inside the package (``marsbullet/assets``); in a source
checkout or editable install they are the top-level ``assets/`` folder. Anything else fails
loudly with the paths that were tried.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def assets_root() -> Path:
    """The folder holding ``urdf/`` and ``terrain/``."""
    packaged = Path(str(resources.files("marsbullet"))) / "assets"
    checkout = Path(__file__).resolve().parents[2] / "assets"
    for candidate in (packaged, checkout):
        if (candidate / "terrain").is_dir():
            return candidate
    raise FileNotFoundError(
        f"marsbullet assets not found (looked in {packaged} and {checkout}); reinstall the package"
    )


def asset_path(*parts: str) -> Path:
    """Path of a shipped asset, e.g. ``asset_path("urdf", "rover.urdf")``; must exist."""
    path = assets_root().joinpath(*parts)
    if not path.exists():
        raise FileNotFoundError(f"shipped asset missing: {path}")
    return path
