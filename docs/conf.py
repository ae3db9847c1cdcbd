"""Sphinx configuration of the sb3_teampref documentation (``sphinx-build -W -b html docs docs/_build``)."""

from __future__ import annotations

import importlib
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("MUJOCO_GL", "egl")  # autodoc imports the package, which imports MuJoCo

project = "sb3_teampref"
author = "sb3_teampref contributors"
copyright = "2026, sb3_teampref contributors"
release = (ROOT / "sb3_teampref" / "version.txt").read_text().strip()
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.viewcode",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
# MyST: ``:::{directive}`` fences, heading anchors (slugs) for links between pages.
myst_enable_extensions = ["colon_fence"]
myst_heading_anchors = 3

# autodoc reads the package's reST ``:param:`` docstrings itself. sphinx.ext.napoleon is left
# out: no docstring here is in Google or NumPy style, and napoleon reads a data or property
# docstring such as ``#: The shipped oracles: ...`` as ``type: description``, which mangles it.
autodoc_default_options = {"members": True, "member-order": "bysource", "show-inheritance": True}
autodoc_typehints = "description"
autodoc_typehints_format = "short"
add_module_names = False

html_theme = "sphinx_rtd_theme"
html_title = f"sb3_teampref {release}"
html_static_path = ["_static"]
html_css_files = ["custom.css"]
html_theme_options = {"navigation_depth": 3, "collapse_navigation": False}


def _import_dotted(path: str):
    """The object a dotted path names (``sb3_teampref.TeamPbrlSAC``), or ``None``."""
    parts = path.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except Exception:  # not a module, or one that does not import
            continue
        try:
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def _resolve_alias(app, env, node, contnode):
    """Resolve a reference to an object by another of its import paths.

    Each object is documented once, under its subpackage (``sb3_teampref.algorithms.TeamPbrlSAC``);
    docstrings also name it by the top-level export (``sb3_teampref.TeamPbrlSAC``), by its
    defining module, or by a bare name in that module. Such a reference goes to the documented
    entry of the same Python object.
    """
    target = node.get("reftarget", "")
    if node.get("refdomain") != "py":
        return None
    if not target.startswith("sb3_teampref."):  # a name relative to the docstring's module
        target = f"{node.get('py:module') or ''}.{target}"
        if not target.startswith("sb3_teampref."):
            return None
    obj = _import_dotted(target)
    if obj is None:
        return None
    domain = env.get_domain("py")
    name = target.rsplit(".", 1)[-1]
    for fullname in domain.objects:
        if fullname != target and fullname.rsplit(".", 1)[-1] == name and _import_dotted(fullname) is obj:
            return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], fullname, node, contnode)
    return None


def setup(app):
    app.connect("missing-reference", _resolve_alias)
