"""The view descriptors by name, with the settings a database records so that queries are
described exactly as its views were."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import numpy as np

from objcat.errors import InputError

DESCRIPTORS = ("sh", "esf")


def default_settings(name: str) -> dict[str, Any]:
    if name == "sh":
        from objcat.shape.sh import SHParams  # numba kernels: loaded when a view is described

        return asdict(SHParams())
    if name == "esf":
        return {"samples": 20000}
    raise InputError("--descriptor", f"unknown descriptor {name!r} (known: "
                     f"{', '.join(DESCRIPTORS)})")


def describe(points: np.ndarray, name: str, settings: dict[str, Any] | None = None,
             seed: int = 0) -> np.ndarray:
    """The named descriptor of a point set; ``seed`` matters only for ESF's sampling."""
    settings = default_settings(name) if settings is None else settings
    if name == "sh":
        from objcat.shape.sh import SHParams, sh_descriptor

        return sh_descriptor(points, SHParams(**settings))
    if name == "esf":
        from objcat.shape.esf import esf_descriptor

        return esf_descriptor(points, seed=seed, samples=int(settings["samples"]))
    raise InputError("--descriptor", f"unknown descriptor {name!r}")
