"""Sphinx configuration of the dlrhit-gym docs: ``pip install -e '.[docs]' && sphinx-build -W docs docs/_build``."""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

project = "dlrhit-gym"
author = "dlrhit-gym developers"
copyright = "2026, dlrhit-gym developers"
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.mathjax", "sphinx.ext.napoleon", "envpages", "repolinks"]
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "make_images.py"]
html_theme = "furo"
html_title = "dlrhit-gym"
html_static_path = []
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the docstrings say the types; the signatures stay short
autodoc_default_options = {"show-inheritance": False}
napoleon_google_docstring = False
napoleon_use_param = False  # "name : text" lines stay one list, as written
