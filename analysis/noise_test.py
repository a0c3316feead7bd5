"""Figure and table: HSMM vs HMM with the leader replaced by noise (figures/, tables/noise_test*).

Usage: python analysis/noise_test.py [RESULTS_DIR] [--out reports]
"""

import sys

from hsmm_study.report.build import artefact_main

if __name__ == "__main__":
    sys.exit(artefact_main("noise_test"))
