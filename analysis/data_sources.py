"""Table: every run of the report with its dataset and data source (tables/data_sources.*).

Usage: python analysis/data_sources.py [RESULTS_DIR] [--out reports]
"""

import sys

from hsmm_study.report.build import artefact_main

if __name__ == "__main__":
    sys.exit(artefact_main("data_sources"))
