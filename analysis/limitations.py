"""The report's limitations (the report's opening section), built from the runs' tables.

Usage: python analysis/limitations.py [RESULTS_DIR] [--out reports]
"""

import sys

from hsmm_study.report.build import artefact_main

if __name__ == "__main__":
    sys.exit(artefact_main("limitations"))
