"""Table and figures: MSE, jaggedness and predictions per reg (tables/, figures/regularisation_*).

Usage: python analysis/regularisation.py [RESULTS_DIR] [--out reports]
"""

import sys

from hsmm_study.report.build import artefact_main

if __name__ == "__main__":
    sys.exit(artefact_main("regularisation"))
