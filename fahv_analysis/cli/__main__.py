"""``python -m fahv_analysis.cli``: the ``fahv`` command."""

import sys

from fahv_analysis.cli import main

if __name__ == "__main__":  # not on import (e.g. by the API docs' autosummary)
    sys.exit(main())
