"""The experiment figures draw what they are given."""

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse, Rectangle

from hsmm_study.plotting import experiments as PE
from hsmm_study.plotting.style import COLOURS


def _ax():
    return Figure().subplots()


def _stats():
    rows = []
    for interaction in ("handshake", "average"):
        for model, mean, sig in (("hsmm", 1.0, False), ("hmm", 2.0, True)):
            rows.append({"interaction": interaction, "approach": model, "metric": "mse_position",
                         "mean": mean, "sd": 0.1, "min": mean - 0.2, "max": mean + 0.2,
                         "significant": sig, "better": "hsmm" if sig else "none",
                         "relative_diff": (mean - 1.0) / 1.0})
    return pd.DataFrame(rows)


def test_model_comparison_bars_heights_colours_and_direction_marks():
    ax = PE.plot_model_comparison(_stats(), ax=_ax())
    bars = [p for p in ax.patches if isinstance(p, Rectangle)]
    assert sorted(b.get_height() for b in bars) == [1.0, 1.0, 2.0, 2.0]
    # hmm is significantly worse than hsmm (twice its MSE) in both groups: said so, with size
    assert [t.get_text().strip() for t in ax.texts] == ["+100 % worse"] * 2
    assert "*" not in "".join(t.get_text() for t in ax.texts)
    hmm_bar = next(b for b in bars if b.get_height() == 2.0)
    assert np.allclose(hmm_bar.get_facecolor()[:3],
                       tuple(int(COLOURS["hmm"][i:i + 2], 16) / 255
                             for i in (1, 3, 5)))
    with pytest.raises(ValueError, match="no rows with metric 'mse_all'"):
        PE.plot_model_comparison(_stats(), metric="mse_all", ax=_ax())


def test_classifier_accuracy_lines_in_percent():
    acc = pd.DataFrame({"interaction": "overall", "classifier": ["a", "a", "b", "b"],
                        "fraction": [0.1, 0.5, 0.1, 0.5], "value": [0.25, 0.75, 0.5, 1.0]})
    ax = PE.plot_classifier_accuracy(acc, ax=_ax())
    lines = {line.get_label(): line for line in ax.get_lines()}
    np.testing.assert_allclose(lines["a"].get_xydata(), [[10, 25], [50, 75]])
    np.testing.assert_allclose(lines["b"].get_ydata(), [50, 100])


def test_gaussians_transition_matrix_durations_and_prediction():
    means = np.array([[0.0, 0.0], [1.0, 1.0]])
    covariances = np.array([np.diag([1.0, 0.25]), np.eye(2)])
    ax = PE.plot_gaussians([np.zeros((3, 2))], means, covariances, order=[1, 0], ax=_ax())
    ellipses = [p for p in ax.patches if isinstance(p, Ellipse)]
    np.testing.assert_allclose([e.center for e in ellipses], [[1.0, 1.0], [0.0, 0.0]])
    assert (ellipses[1].width, ellipses[1].height) == pytest.approx((4.0, 2.0))  # 2 SD
    assert [t.get_text() for t in ax.texts] == ["1", "2"]

    matrix = np.array([[0.0, 1.0], [0.3, 0.7]])
    ax = PE.plot_transition_matrix(matrix, order=[1, 0], ax=_ax())
    np.testing.assert_allclose(ax.images[0].get_array(), [[0.7, 0.3], [1.0, 0.0]])

    pmf = np.array([[0.5, 0.5, 0.0], [0.0, 0.0, 1.0]])
    ax = PE.plot_durations(pmf, rate_hz=2.0, ax=_ax())
    np.testing.assert_allclose(ax.get_lines()[1].get_xydata(), [[0.5, 0], [1.0, 0], [1.5, 1]])

    truth = np.arange(6.0).reshape(3, 2)
    ax = PE.plot_prediction(truth, {"hsmm": truth + 1}, dim=[0, 1], ax=_ax())
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels.count("ground truth") == 1 and labels.count("hsmm") == 1
    np.testing.assert_allclose(ax.get_lines()[3].get_ydata(), truth[:, 1] + 1)


def test_confusion_matrix_cells_and_an_inner_panel_without_ticks():
    rows = [("a", "a", 3, 0.75), ("a", "b", 1, 0.25), ("b", "b", 2, 1.0), ("b", "a", 0, 0.0)]
    confusion = pd.DataFrame(
        [{"classifier": "vote", "observed_percent": 50.0, "true": t, "predicted": p,
          "count": c, "fraction": f} for t, p, c, f in rows]
        + [{"classifier": "vote", "observed_percent": 50.0, "true": "a", "predicted": "b",
            "count": 2, "fraction": np.nan}])  # a second row of one cell adds to it
    ax = PE.plot_confusion_matrix(confusion, "vote", 50.0, ax=_ax())
    np.testing.assert_allclose(ax.images[0].get_array(), [[0.75, 0.25], [0.0, 1.0]])
    assert [t.get_text() for t in ax.texts] == ["3", "3", "0", "2"]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["a", "b"]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("predicted", "true")
    inner = PE.plot_confusion_matrix(confusion, "vote", 50.0, ax=_ax(), x_labels=False,
                                     y_labels=False)
    assert (list(inner.get_xticks()), list(inner.get_yticks())) == ([], [])
    assert (inner.get_xlabel(), inner.get_ylabel()) == ("", "")
    assert [t.get_text() for t in inner.texts] == ["3", "3", "0", "2"]
