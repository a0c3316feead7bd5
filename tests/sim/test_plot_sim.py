"""The simulation figures draw what they are given."""

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_hex, to_rgb
from matplotlib.figure import Figure

from hsmm_study.plotting import style
from hsmm_study.plotting.sim import plot_frame_strip, plot_hand_distance, plot_reach_feasibility
from hsmm_study.plotting.style import colour


def test_frame_strip_places_every_image_side_by_side(rng):
    images = [rng.integers(0, 255, (12, 20, 3), dtype=np.uint8) for _ in range(3)]
    ax = plot_frame_strip(images, times=[0.0, 1.0, 2.0], gap=4)
    strip = np.asarray(ax.images[0].get_array())
    assert strip.shape == (12, 3 * 20 + 2 * 4, 3)
    np.testing.assert_array_equal(strip[:, 24:44], images[1])
    assert [t.get_text() for t in ax.texts] == ["t = 0.0 s", "t = 1.0 s", "t = 2.0 s"]


def test_frame_strip_draws_on_a_given_axes(rng):
    ax = Figure().subplots()
    assert plot_frame_strip([rng.integers(0, 255, (4, 4, 3), dtype=np.uint8)], ax=ax) is ax


def test_frame_strip_rejects_mismatched_images():
    with pytest.raises(ValueError, match="share one"):
        plot_frame_strip([np.zeros((4, 4, 3)), np.zeros((5, 4, 3))])
    with pytest.raises(ValueError, match="at least one"):
        plot_frame_strip([])


def test_hand_distance_draws_one_line_per_controller():
    t = np.linspace(0.0, 2.0, 50)
    data = pd.concat(
        [
            pd.DataFrame({"controller": name, "time": t, "distance": d})
            for name, d in [("hsmm", 0.3 + 0 * t), ("hsmm_ik", 0.1 + 0.05 * t)]
        ]
    )
    ax = plot_hand_distance(data, contact_span=(0.5, 1.5), contact_distance=0.1)
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert {"hsmm", "hsmm_ik", "contact threshold"} <= set(lines)
    np.testing.assert_allclose(lines["hsmm_ik"].get_ydata(), 0.1 + 0.05 * t)
    # the report's colour of each controller
    assert to_hex(lines["hsmm_ik"].get_color()) == colour("hsmm_ik")
    assert to_hex(lines["hsmm"].get_color()) == colour("hsmm")
    assert ax.get_xlabel() == "time (s)"


def test_hand_distance_needs_its_columns():
    with pytest.raises(ValueError, match="distance"):
        plot_hand_distance(pd.DataFrame({"controller": ["a"], "time": [0.0]}))


def test_reach_feasibility_grid_labels_every_placement_and_outlines_the_main():
    table = pd.DataFrame({
        "height_offset": [0.0, 0.0, -0.45, -0.45],
        "human_distance": [0.75, 0.85, 0.75, 0.85],
        "reach_feasibility": [0.0, 0.0, 0.96, 0.55],
        "main": [False, False, True, False],
    })
    ax = plot_reach_feasibility(table)
    labels = sorted(t.get_text() for t in ax.texts)
    assert labels == ["0 %", "0 %", "55 %", "96 %"]
    vermillion = to_rgb(style.OKABE_ITO["vermillion"])  # the palette's, not a pure red
    outlined = [p for p in ax.patches if np.allclose(p.get_edgecolor()[:3], vermillion)]
    assert len(outlined) == 1
    # rows from the highest offset down: the main (-0.45 m, 0.75 m) is row 1, column 0
    assert outlined[0].get_xy() == (-0.5, 0.5)
    with pytest.raises(ValueError, match="reach_feasibility"):
        plot_reach_feasibility(table.drop(columns="reach_feasibility"))
