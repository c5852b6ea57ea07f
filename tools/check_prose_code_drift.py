"""The drift checker as a script: `python tools/check_prose_code_drift.py [--html
_build/html]`.

Same check as `python -m tools check`; exit 0 only when chapters, tangled
files, built pages and results agree.
"""

import sys
from pathlib import Path

# run as a loose script from anywhere
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tools.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(["check", *sys.argv[1:]]))
