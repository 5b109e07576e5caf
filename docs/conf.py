"""Sphinx configuration of handdyn's documentation site (``make docs``; ``make test`` builds it with ``-W``).

The API reference is generated from the docstrings (``_ext/handdyn_apigen.py`` writes one page per public
subpackage, in the book's order, from each ``__all__``); the tutorials are MyST pages whose ``python`` code blocks
run at build time (``_ext/handdyn_exec.py``), so their numbers and plots are the library's current output. MathJax
is vendored (sphinx-mathjax-offline copies it into ``_static/mathjax``): the built site loads nothing from the
network.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
# The checkout's own sources first (as pytest does), not whatever handdyn the environment has installed.
sys.path.insert(0, str(DOCS.parent / "src"))
sys.path.insert(0, str(DOCS / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")

project = "handdyn"
author = "the handdyn developers"
copyright = "the handdyn developers"
release = version = "0.1.0"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx-mathjax-offline",  # MathJax 3 files shipped in the package, copied into _static/mathjax
    "handdyn_apigen",
    "handdyn_exec",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "**/.ipynb_checkpoints"]
templates_path: list[str] = []

# --- MathJax, offline ----------------------------------------------------------------------------------------
mathjax_path = "mathjax/tex-chtml.js"

# --- MyST: the markdown pages --------------------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 4  # scene_reference.md links to its headings (#handrobot, #pose, ...)

# --- autodoc and numpydoc ------------------------------------------------------------------------------------
autodoc_typehints = "none"  # the numpydoc Parameters sections carry the types and shapes
autodoc_member_order = "bysource"
autodoc_default_options = {"exclude-members": "model_config, model_fields, model_computed_fields"}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_attributes_as_param_list = True

# A broken cross-reference fails the build (with -W). References to other projects (no intersphinx: the build is
# offline) and to builtins are not checked.
nitpicky = True
# scene_reference.md is generated with one level-1 title and level-3 entries (its layout, not a defect).
suppress_warnings = ["myst.header"]
nitpick_ignore_regex = [
    (r"py:.*", r"(numpy|np|scipy|sympy|mujoco|pinocchio|pin|clarabel|pydantic|matplotlib|plotly|pyarrow|numba"
               r"|pathlib|typing|collections|dataclasses|enum|abc|os|json|io)(\..*)?"),
    (r"py:.*", r"(int|float|complex|bool|str|bytes|list|tuple|dict|set|frozenset|object|type|None|callable"
               r"|Exception|ValueError|TypeError|RuntimeError|ArithmeticError|LookupError|KeyError|IndexError"
               r"|RuntimeWarning|UserWarning|Warning|Path|ndarray|ArrayLike|NDArray|Callable|Iterable|Iterator"
               r"|Sequence|Mapping|Any|array-like|array_like|optional)"),
]

# --- HTML -----------------------------------------------------------------------------------------------------
html_theme = "furo"
html_title = "handdyn"
html_static_path = ["_static"]
html_css_files = ["handdyn.css"]
html_copy_source = False
html_show_sourcelink = False

# --- handdyn's extensions ---------------------------------------------------------------------------------------
# Pages whose ```python blocks run at build time, in order, one namespace per page (as tests/test_docs.py runs them).
handdyn_exec_pages = ["getting_started", "tutorial_*"]
if os.environ.get("HANDDYN_DOCS_NO_EXEC"):  # a quick look at the API pages while writing docstrings
    handdyn_exec_pages = []
