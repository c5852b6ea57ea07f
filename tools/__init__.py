"""The literate toolchain: chapters (MyST) <-> tangled files <-> built pages <-> results.

One parser (chapter.py), one fingerprint function (fingerprint.py), one writer that plans,
checks and then writes (writer.py); every command (tangle, stitch, check, notebooks) is a
thin layer over those. Run as `python -m tools COMMAND`; see tools/README.md.
"""
