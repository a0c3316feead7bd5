"""Table and figure: accuracy vs observed steps beside the paper
(tables/, figures/classifier_accuracy.*).

Usage: python analysis/classifier_accuracy.py [RESULTS_DIR] [--out reports]
"""

import sys

from hsmm_study.report.build import artefact_main

if __name__ == "__main__":
    sys.exit(artefact_main("classifier_accuracy"))
