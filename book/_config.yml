title: zero2robot
author: the zero2robot authors
copyright: "2026"
only_build_toc_files: true
execute:
  execute_notebooks: "off"  # pages render committed run results; they are never executed at build time
parse:
  # Set explicitly: JB1's default enables linkify, which turns `bc.py` into a link.
  myst_enable_extensions:
    - colon_fence
    - dollarmath
    - substitution
sphinx:
  config:
    html_show_copyright: false
    html_last_updated_fmt: ""
