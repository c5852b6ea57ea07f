"""The literate toolchain: chapters (MyST) <-> tangled files <-> built pages <-> results
<-> notebooks.

Run as `python -m tools COMMAND`. The module map and every syntax are in
tools/README.md; why the book is built this way is the book's "How this book is built"
page (book/how-this-book-is-built.md).
"""
