"""Table: states and reg per interaction beside the paper's (tables/hyperparameters.*).

Usage: python analysis/hyperparameters_table.py [RESULTS_DIR] [--out reports]
"""

import sys

from hsmm_study.report.build import artefact_main

if __name__ == "__main__":
    sys.exit(artefact_main("hyperparameters_table"))
