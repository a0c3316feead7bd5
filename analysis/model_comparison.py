"""Figure and tables: MSE per approach, per interaction and averaged
(figures/, tables/model_comparison*).

Usage: python analysis/model_comparison.py [RESULTS_DIR] [--out reports]
"""

import sys

from hsmm_study.report.build import artefact_main

if __name__ == "__main__":
    sys.exit(artefact_main("model_comparison"))
