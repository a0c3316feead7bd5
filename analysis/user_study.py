"""Tables and figures: user-study items, ANOVA, t-tests, would-repeat, demographics
(tables/, figures/study_*).

Usage: python analysis/user_study.py [RESULTS_DIR] [--out reports]
"""

import sys

from hsmm_study.report.build import artefact_main

if __name__ == "__main__":
    sys.exit(artefact_main("user_study"))
