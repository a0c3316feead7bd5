"""Table and figures: Pepper trial metrics, hand distance, frame strips
(tables/pepper_trials.*, figures/pepper_*, sim_*).

Usage: python analysis/simulation.py [RESULTS_DIR] [--out reports]
"""

import sys

from hsmm_study.report.build import artefact_main

if __name__ == "__main__":
    sys.exit(artefact_main("simulation"))
