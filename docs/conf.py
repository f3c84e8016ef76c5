"""Sphinx configuration of granular's documentation site.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html`` (no network: intersphinx is
off). The pages generated from the code (the API lists, the config keys, the files' variables) are
written when this file is read (``docs/_ext/generate.py``: ``reference/api/*.rst`` and
``_generated/*.md``, both ignored by git), so they cannot drift from the code.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import generate  # noqa: E402

import granular  # noqa: E402

# before Sphinx looks for pages: the API pages, the config keys and the files' variables, from the code
granular_public_names = generate.write_all(HERE)

os.environ.setdefault("MPLBACKEND", "Agg")

project = "granular"
author = "the granular authors"
copyright = "the granular authors (MIT licence)"
release = version = granular.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "sphinx_design",
    "sphinx_gallery.gen_gallery",
    "generate",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = [
    "_build",
    "_generated/**/*.md",  # included into the reference pages, not pages of their own
    "**/README.rst",  # the gallery's own headers (sphinx-gallery reads them)
    "examples/*.py",
    "tutorial/*.py",
]
templates_path = ["_templates"]
# a literal block without a language (the docstrings' diagrams, a results tree) is text, not Python
highlight_language = "none"
html_static_path = ["_static"]

# -- the theme -------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"granular {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "header_links_before_dropdown": 8,
    "navbar_align": "left",
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
    "secondary_sidebar_items": ["page-toc"],
}
html_sidebars = {"index": [], "changelog": []}
html_show_sourcelink = False

# -- MyST (the Markdown pages) --------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 4
# the generated tables (docs/_generated/*.md) start below level 1: they are included under a heading
suppress_warnings = ["myst.header"]

# -- API reference ---------------------------------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = True
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_attributes_as_param_list = False
# numpydoc's checks of every public docstring: GL08 a docstring, SS01 a summary, SS03 ending in a period,
# PR02 no parameter that the signature lacks, PR10 "name : type" spacing, PR08 a
# description that starts with a capital letter, RT03 a description of what is returned, YD01 a Yields
# section for a generator. The names users call first (generate.STRICT) also need every parameter and
# what they return documented (PR01, RT01): checked by docs/_ext/generate.py.
numpydoc_validation_checks = {"GL08", "SS01", "SS03", "PR02", "PR08", "PR10", "RT03", "YD01"}
# constants: numpydoc would read the docstring of their value's type; they are documented by #: comments
numpydoc_validation_exclude = {r"\.__\w+__$", r"\.[A-Z][A-Z0-9_]*$"}

# no network: no intersphinx inventories fetched; the names of other packages stay literal
intersphinx_mapping: dict = {}
# every reference to a name of granular must resolve (a :func: to a missing name fails the build)
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(xarray|numpy|np|scipy|SALib|matplotlib|netCDF4|h5py|snakemake|numba|json|os|pathlib)(\..*)?"),
]

# -- sphinx-gallery (the tutorial and the examples, executed at build time) -----------------------
sphinx_gallery_conf = {
    "examples_dirs": ["tutorial", "examples"],
    "gallery_dirs": ["generated/tutorial", "generated/examples"],
    "filename_pattern": r".*\.py$",  # every script runs: its output and figures are the page's
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "plot_gallery": "True",
    "image_scrapers": ("matplotlib",),
    "matplotlib_animations": False,
    "abort_on_example_error": True,
    "min_reported_time": 1,
    "reset_modules": ("matplotlib",),
    "first_notebook_cell": None,
    "reference_url": {"granular": None},
}
