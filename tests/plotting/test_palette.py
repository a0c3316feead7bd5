"""Every figure function takes its colours from the one palette: a name (interaction,
approach, controller, classifier, condition) has the same colour in every figure."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from hsmm_study.plotting import experiments as PE
from hsmm_study.plotting import sim as PS
from hsmm_study.plotting import study as PU
from hsmm_study.plotting import style

INTERACTIONS = list(style.INTERACTION_COLOURS)
APPROACHES = list(style.APPROACH_COLOURS)
CONTROLLERS = list(style.CONTROLLER_COLOURS)


def _ax():
    return style.new_figure(figsize=(style.MAX_FIGURE_WIDTH, 4.0))[1][0, 0]


def _bars_table():
    rows = []
    for interaction in INTERACTIONS:
        for k, approach in enumerate(APPROACHES):
            mean = 1.0 + k
            rows.append({"interaction": interaction, "approach": approach, "against": "hsmm",
                         "metric": "mse_position", "mean": mean, "sd": 0.1, "min": mean - .2,
                         "max": mean + .2, "significant": k > 0, "relative_diff": float(k),
                         "better": "hsmm" if k > 0 else "none"})
    return pd.DataFrame(rows)


def _selection():
    return pd.DataFrame([{"interaction": i, "metric": "bic", "n_states": n, "value": n * 1.5}
                         for i in INTERACTIONS for n in (2, 3, 4)])


def _accuracy_ci():
    return pd.DataFrame([{"interaction": "overall", "classifier": c, "fraction": f,
                          "mean": f, "ci_low": f - .1, "ci_high": f + .1}
                         for c in style.CLASSIFIER_COLOURS for f in (0.2, 0.6)])


def _accuracy():
    return pd.DataFrame([{"interaction": "overall", "classifier": c, "fraction": f,
                          "value": f} for c in style.CLASSIFIER_COLOURS for f in (0.2, 0.6)])


def _distance():
    t = np.linspace(0, 2, 20)
    return pd.concat([pd.DataFrame({"controller": c, "time": t, "distance": 0.1 + k * t})
                      for k, c in enumerate(CONTROLLERS)])


def _placement():
    return pd.DataFrame([{"height_offset": h, "controller": c, "demo": d, "metric": "sparc",
                          "value": h + k + d} for k, c in enumerate(CONTROLLERS)
                         for h in (-0.1, 0.0) for d in (0, 1)])


def _study():
    desc = pd.DataFrame([{"item": i, "condition": c, "mean": 4.0 + k, "SD": 1.0}
                         for i in ("pleasantness", "naturalness")
                         for k, c in enumerate(("hsmm", "hard_coded"))])
    pairwise = pd.DataFrame([{"item": "pleasantness", "A": "hsmm", "B": "hard_coded",
                              "mean_diff": -1.0, "cohen_dz": -0.8, "p_corr": 0.01}])
    return desc, pairwise


FIGURES = {
    "model_comparison": lambda ax: PE.plot_model_comparison(_bars_table(), ax=ax),
    "noise_test": lambda ax: PE.plot_noise_test(_bars_table(), ax=ax),
    "selection_scores": lambda ax: PE.plot_selection_scores(_selection(), ax=ax),
    "accuracy_with_ci": lambda ax: PE.plot_accuracy_with_ci(_accuracy_ci(), ax=ax),
    "classifier_accuracy": lambda ax: PE.plot_classifier_accuracy(_accuracy(), ax=ax),
    "prediction": lambda ax: PE.plot_prediction(
        np.zeros((5, 2)), {a: np.ones((5, 2)) for a in ("hsmm", "hmm")}, dim=[0, 1], ax=ax,
        dim_names=["x", "y"]),
    "hand_distance": lambda ax: PS.plot_hand_distance(_distance(), ax=ax),
    "metric_by_placement": lambda ax: PS.plot_metric_by_placement(_placement(), "sparc", ax=ax,
                                                                  unit="1"),
    "item_means": lambda ax: PU.plot_item_means(*_study(), ax=ax, scale=(1, 7)),
}


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_every_legend_entry_of_a_known_name_has_its_palette_colour(name):
    ax = FIGURES[name](_ax())
    shown = style.legend_colours(ax.figure)
    known = {label: style.colour(label) for label in shown if label in style.COLOURS}
    assert known, f"{name}: no legend entry names a palette entry ({sorted(shown)})"
    assert {label: shown[label] for label in known} == known
    assert style.legends_over_data(ax.figure) == []  # after its layout pass, reused:
    assert style.smallest_shown_text(ax.figure, laid_out=True).font_points >= style.MIN_FONT_PT


def test_an_interaction_has_one_colour_in_every_figure_that_draws_interactions():
    """Interaction lines of the selection scores and the user study's per-interaction data
    share the palette's colours; a name missing from the palette would fall back to a cycle
    colour that depends on its position, which this test would catch."""
    seen: dict[str, set[str]] = {}
    for order in (INTERACTIONS, INTERACTIONS[::-1]):
        scores = _selection().set_index("interaction").loc[order].reset_index()
        for label, colour in style.legend_colours(
                PE.plot_selection_scores(scores, ax=_ax()).figure).items():
            seen.setdefault(label, set()).add(colour)
    assert seen == {i: {style.colour(i)} for i in INTERACTIONS}


def test_states_are_coloured_from_the_sequential_map_without_repeats():
    means = np.arange(16.0).reshape(8, 2)
    covariances = np.array([np.eye(2) * 0.1] * 8)
    ax = PE.plot_gaussians([means], means, covariances, ax=_ax())
    edges = [tuple(p.get_edgecolor()) for p in ax.patches]
    assert len(set(edges)) == 8
    ax = PE.plot_durations(np.full((8, 5), 0.2), ax=_ax())
    lines = [line.get_color() for line in ax.get_lines()]
    assert lines == style.state_colours(8)


def test_significance_says_its_direction_and_size():
    assert PE.direction_label("position_only", "position_only", -0.123, True) == "−12 % better"
    assert PE.direction_label("hmm", "hsmm", 0.3, True) == "+30 % worse"
    assert PE.direction_label("hmm", "none", 0.3, False) == ""
    ax = PE.plot_model_comparison(_bars_table(), ax=_ax())
    marks = {t.get_text().strip() for t in ax.texts}
    assert marks == {"+100 % worse", "+200 % worse", "+300 % worse", "+400 % worse"}
    desc, pairwise = _study()
    assert PU.pair_mark(next(pairwise.itertuples(index=False))) == \
        "*, hard_coded higher, d=0.80"
