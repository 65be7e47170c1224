"""Sphinx configuration of the API reference (``make docs``): autodoc of the Python API's docstrings."""

import os
import sys

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))

project = "fuzzy_foaic"
author = "the fuzzy_foaic authors"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon"]
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "undoc-members": False}
napoleon_google_docstring = True
napoleon_numpy_docstring = False
default_role = "literal"
html_theme = "alabaster"
exclude_patterns = ["_build"]
# cross-references to names outside this reference (numpy, pandas, the engines) are left as text
nitpicky = False
