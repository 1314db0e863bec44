"""What an installed interface package holds: its share directory and its type hashes."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path


def share_directory(package: str) -> Path:
    """share/``package`` of the installed package: the ament prefixes, else this venv."""
    prefixes = [*os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep), sys.prefix]
    for prefix in filter(None, prefixes):
        share = Path(prefix) / "share" / package
        if share.is_dir():
            return share
    raise AssertionError(f"no share/{package} under {prefixes}")


def generated_type_hashes(package: str, interface: str) -> dict[str, str]:
    """The RIHS01 hash of each type in ``interface`` (``msg/Name``) of ``package``, by its
    full type name, as rosidl generated them (``ros2 topic info -v`` shows the same)."""
    description = json.loads((share_directory(package) / f"{interface}.json").read_text())
    return {entry["type_name"]: entry["hash_string"] for entry in description["type_hashes"]}
