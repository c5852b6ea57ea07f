"""Sphinx extension: pages that send no icon-font script.

pydata-sphinx-theme's layout loads `_static/scripts/fontawesome.js` (1.49 MB, the whole
Font Awesome icon set as JavaScript that swaps each `<i class="fa-...">` for an SVG) on
every page; it was most of what a chapter page transferred before the reader did
anything. The theme's own stylesheet already carries Font Awesome's web-font rules
(`.fa-solid`, `.fa-bars:before`, ...) and its `@font-face`, which its admonitions use
anyway, so without the script the same `<i>` icons are drawn from the web font
(fa-solid-900.woff2, 156 kB, fetched only where an icon shows).

templates/layout.html extends the theme's layout and drops that one `<script>` line from
its `css` block; nothing else of the theme changes.
"""

from pathlib import Path

TEMPLATES = Path(__file__).resolve().parent / "templates"


def _templates(app, config):
    config.templates_path = [str(TEMPLATES), *config.templates_path]


def setup(app):
    app.connect("config-inited", _templates)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
