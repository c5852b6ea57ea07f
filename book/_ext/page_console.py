"""Sphinx extension: pages that log no console errors of the book theme's own making.

Two errors come with jupyter-book 1.x's theme stack on every page served over HTTP:

- `SyntaxError: Identifier 'THEBE_JS_URL' has already been declared`: sphinx-thebe adds
  its inline configuration script once per build it sees, so a page can carry it twice.
  This book never runs code in the page (chapters show committed results), so the thebe
  scripts are dropped altogether; that also removes the page's only reference to a CDN.
- `Got invalid theme mode: undefined`: pydata-sphinx-theme reads `<html data-mode>`,
  which the book theme's layout never sets. A first inline script sets it from the
  reader's saved choice (light, dark or auto), as pydata-sphinx-theme's own layout does.
"""

THEME_MODE = """(() => {
  let mode = "auto";
  try { mode = localStorage.getItem("mode") || "auto"; } catch (error) { /* storage blocked: keep auto */ }
  document.documentElement.dataset.mode = ["light", "dark", "auto"].includes(mode) ? mode : "auto";
})();"""


def _is_thebe(script) -> bool:
    filename = getattr(script, "filename", "") or ""
    body = (getattr(script, "attributes", None) or {}).get("body", "")
    return "thebe" in filename or "THEBE_JS_URL" in body


def _drop_thebe(app, pagename, templatename, context, doctree):
    scripts = context.get("script_files")
    if scripts is not None:
        context["script_files"] = [
            script for script in scripts if not _is_thebe(script)
        ]


def setup(app):
    app.add_js_file(None, body=THEME_MODE, priority=1)  # before every theme script
    # after the extensions that add scripts
    app.connect("html-page-context", _drop_thebe, priority=900)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
