"""The web console's files: static pages, their script and style, and the vendored JavaScript
libraries (``static/vendor/``, each with its licence and version in ``VENDORED.md``).

Nothing here touches the store: the pages read the same JSON endpoints planners use. The routes that
serve these files are ``app/routes/console.py`` (the pages) and ``app/routes/docs.py`` (``/docs``,
``/redoc``); ``app/main.py`` mounts ``STATIC`` under ``/static``.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["STATIC", "VENDOR", "STATIC_URL"]

#: The folder served under :data:`STATIC_URL`.
STATIC = Path(__file__).parent / "static"
#: The vendored libraries (npm dists), one folder each.
VENDOR = STATIC / "vendor"
#: Where the app mounts :data:`STATIC`.
STATIC_URL = "/static"
