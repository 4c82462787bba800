"""The labelling web app: choose sets of coloured plane regions as examples of a class.

``objcat label SCENES_DIR --dataset DATASET.json`` serves :func:`create_app` on
127.0.0.1; the page lives in ``static/`` (plain HTML, CSS and JavaScript, no build step).
"""

from typing import TYPE_CHECKING

from objcat.lazy import lazy_exports

if TYPE_CHECKING:
    from objcat.label.app import create_app

__all__ = ["create_app"]

__getattr__, __dir__ = lazy_exports(__name__, {
    "create_app": "objcat.label.app",
})
