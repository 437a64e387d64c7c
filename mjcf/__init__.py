"""MJCF assets shipped with the package; `path(name)` gives an asset's file path."""

from importlib import resources
from pathlib import Path


def path(name: str) -> Path:
    """The installed path of an MJCF asset, e.g. `path("door_world.xml")`."""
    file = resources.files(__name__) / name
    if not file.is_file():
        available = sorted(
            p.name for p in resources.files(__name__).iterdir() if p.suffix == ".xml"
        )
        raise FileNotFoundError(f"MJCF asset {name!r} not found; available: {available}")
    return Path(str(file))
