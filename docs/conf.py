"""Sphinx configuration of granstab's reference site: the pages of docs/
(Markdown, through myst-parser) and the API from the docstrings (autodoc,
napoleon). Build it with `sphinx-build -W --keep-going docs docs/_build/html`
(README.md, "Reference site")."""

import re
from importlib.metadata import version as _version

project = "granstab"
author = "the granstab developers"
release = _version("granstab")
version = release

extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon", "myst_parser"]
source_suffix = {".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "tutorial.py"]

autodoc_default_options = {"members": True, "undoc-members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
napoleon_google_docstring = True
napoleon_numpy_docstring = True
myst_heading_anchors = 3

html_theme = "furo"
html_title = f"granstab {release}"


# The docstrings are plain text in the house style (|f|, x^2, a*b, indented
# continuation lines), not reStructuredText: after napoleon has turned any
# Google/NumPy sections into fields, the characters reST would read as markup
# are escaped, and a blank line is put where the indentation changes, so
# that each docstring renders as the text it is, with no warning.
_MARKUP = re.compile(r"(?<!\\)([|*])")


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def plain_text_docstring(app, what, name, obj, options, lines) -> None:
    out: list[str] = []
    for line in lines:
        escaped = line if line.lstrip().startswith((":", ">>>", "...")) else _MARKUP.sub(r"\\\1", line)
        if out and out[-1].strip() and line.strip() and _indent(line) != _indent(out[-1]):
            out.append("")
        out.append(escaped)
    lines[:] = out


def setup(app):
    app.connect("autodoc-process-docstring", plain_text_docstring, priority=600)
