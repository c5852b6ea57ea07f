"""The page's HTML contract: the classes and attributes a built page carries that the
checker reads back.

book/_ext/zero2robot_book.py writes them and tools/built_page.py and tools/page_prose.py
read them, both from here, so a renamed class cannot make the checker read nothing.
Classes the extension writes only for book/_static's CSS (z2r-exercise, z2r-colab, ...)
are not part of it; the plot's seal comment is tools/plots.py's (SEAL_START).
"""

# A region panel: its header's region id and fingerprint, then the code in a <pre>.
REGION = "z2r-region"
REGION_HEADER = "z2r-region-header"
REGION_NAME = "z2r-region-name"
FINGERPRINT = "z2r-fingerprint"
# The colophon: one entry a region, with the same REGION_NAME and FINGERPRINT spans.
COLOPHON = "z2r-colophon"
COLOPHON_ENTRY = "z2r-colophon-entry"
# A value from results/: its text, then a STALE span when its run is stale.
RESULT = "z2r-result"
STALE = "z2r-stale"
MISSING = "z2r-missing"
# A results table: its header cells and each body row's first cell are read back.
RESULTS_TABLE = "z2r-results-table"
# The table of what the declared runs cost (tools/costs.py), read back whole.
RUN_COSTS = "z2r-run-costs"
# One wall-clock tier line.
WALLCLOCK_TIER = "z2r-wallclock-tier"
# A predict box's reveal, whose ANSWER attribute holds the measured answer.
PREDICT_REVEAL = "z2r-predict-reveal"
ANSWER = "data-answer"
