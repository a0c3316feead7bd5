"""Figures and tables: trained handshake and rocket fist bump models
(figures/model_*, transitions_*).

Usage: python analysis/model_inspection.py [RESULTS_DIR] [--out reports]
"""

import sys

from hsmm_study.report.build import artefact_main

if __name__ == "__main__":
    sys.exit(artefact_main("model_inspection"))
