"""Table and figure: model-selection scores over n_states (tables/ and figures/model_selection.*).

Usage: python analysis/model_selection.py [RESULTS_DIR] [--out reports]
"""

import sys

from hsmm_study.report.build import artefact_main

if __name__ == "__main__":
    sys.exit(artefact_main("model_selection"))
