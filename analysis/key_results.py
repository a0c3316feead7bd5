"""The report's key results (the report's opening section), built from the runs' tables.

Usage: python analysis/key_results.py [RESULTS_DIR] [--out reports]
"""

import sys

from hsmm_study.report.build import artefact_main

if __name__ == "__main__":
    sys.exit(artefact_main("key_results"))
