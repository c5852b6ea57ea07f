# Built from the repo root so chapters/ (the sources) need no copy or link:
#   python -m tools book (make book; the command line is tools/book_build.py's)
# Only the toc's pages are read; the excludes keep Sphinx from even walking the big folders.
title: zero2robot
author: the zero2robot authors
copyright: "2026"
only_build_toc_files: true
exclude_patterns:
  - ".*"
  - "**/.*"
  - .venv
  - _build
  - outputs
  - node_modules
  - web
  - notebooks
  - results
  - curriculum
  - tests
  - tools
  - benchmarks
  - "**/.ipynb_checkpoints"
  - README.md
execute:
  execute_notebooks: "off"  # pages render committed run results; they are never executed at build time
parse:
  # Set explicitly: JB1's default enables linkify, which turns `bc.py` into a link.
  myst_enable_extensions:
    - colon_fence
    - dollarmath
    - substitution
sphinx:
  local_extensions:
    zero2robot_book: _ext  # relative to this file
    playground: _ext  # the chapter's policy live in the page (web/)
    page_console: _ext  # no console errors from the theme stack
    page_weight: _ext  # no 1.49 MB icon-font script on every page
    downloads: _ext  # the code archive and each chapter's notebook from the site
    precompress: _ext  # .gz copies of the largest files, beside them, for hosts that send them
  config:
    include_patterns: ["book/**", "chapters/**"]  # Sphinx reads nothing else in the repo
    html_show_copyright: false
    html_favicon: book/_static/favicon.svg  # relative to the repo root; else browsers ask for /favicon.ico
    html_last_updated_fmt: ""
    smartquotes: false  # a code book: `--seed` must not turn into an en dash
    zero2robot_tiers: [cpu-laptop, t4]
    # "Open in Colab" (tools/README.md): OWNER/NAME of the published GitHub repository and its branch.
    # Unset (null) until the course is published: the button then says "soon" and links nowhere.
    zero2robot_published_repo: null
    zero2robot_published_branch: main
