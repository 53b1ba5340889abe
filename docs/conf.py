"""Sphinx configuration of the fxcb documentation (`make docs`: sphinx-build -W).

Pages are Markdown (MyST).  A new page is a file under guide/ (or beside this file)
named in the toctree of its index; a new gallery example is a file
gallery_src/plot_<name>.py (run at build time: keep it to seconds).
"""
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent))
# the gallery's examples run in this process: one BLAS thread, as the tests do
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

project = "fxcb"
author = "the fxcb developers"
copyright = "2026, the fxcb developers"

extensions = [
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "fxcb_schema",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3
exclude_patterns = ["_build", "gallery_src"]
templates_path: list[str] = []

html_theme = "alabaster"
html_theme_options = {
    "page_width": "96%",
    "sidebar_width": "250px",
    "body_max_width": "none",
    "description": "Craig–Bampton flexible bodies with reference conditions",
    "fixed_sidebar": True,
}
html_sidebars = {"**": ["about.html", "navigation.html", "relations.html", "searchbox.html"]}
html_static_path = ["_static"]
html_css_files = ["fxcb.css"]

sphinx_gallery_conf = {
    "examples_dirs": "gallery_src",
    "gallery_dirs": "gallery",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "min_reported_time": 1,
}
