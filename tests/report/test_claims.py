"""Key-result sentences say what their table says: direction, effect, CI, test and p."""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest

from hsmm_study.report import claims

REPO = Path(__file__).resolve().parents[2]


def _row(interaction, approach, mean, mean_diff, p, better, against="hsmm"):
    significant = p < 0.05
    return {"interaction": interaction, "approach": approach, "metric": "mse_position",
            "mean": mean, "against": against, "mean_diff": mean_diff,
            "ci_low": mean_diff - 1e-4, "ci_high": mean_diff + 1e-4,
            "relative_diff": mean_diff / (mean - mean_diff), "better": better,
            "t": mean_diff / 5e-5, "df": 99.0, "p": p, "significant": significant,
            "test": "corrected resampled t"}


@pytest.fixture
def stats():
    rows = [
        {"interaction": "average", "approach": "hsmm", "metric": "mse_position", "mean": 0.005,
         "against": "hsmm"},
        _row("average", "hmm", 0.004, -0.001, 1e-4, "hmm"),
        _row("hand_wave", "hmm", 0.003, -0.0005, 0.01, "hmm"),
        _row("handshake", "hmm", 0.006, 0.002, 0.001, "hsmm"),
        _row("rocket_fist_bump", "hmm", 0.005, 0.0001, 0.4, "none"),
        _row("average", "position_only", 0.0052, 0.0002, 0.3, "none"),
        _row("parachute_fist_bump", "position_only", 0.002, -0.0004, 0.02, "position_only"),
    ]
    return pd.DataFrame(rows)


def test_the_average_winner_and_its_evidence_are_stated(stats):
    sentences = claims.paired_claims(stats, "position MSE", "m²")
    first = sentences[0]
    assert first.startswith("On the average over interactions, `hmm` has the lower position")
    assert "`hmm` 0.004 vs `hsmm` 0.005 m²" in first and "hmm − hsmm: −20.0 %" in first
    assert "t(99) = -20" in first and "p = 0.0001" in first
    assert "95 % CI [-0.0011, -0.0009]" in first


def test_a_reversal_is_stated_as_plainly_as_the_win(stats):
    sentences = claims.paired_claims(stats, "position MSE", "m²")
    reversal = [s for s in sentences if "handshake" in s]
    assert len(reversal) == 1
    assert reversal[0].startswith("Reversal: On handshake, `hsmm` has the lower")
    assert "better than `hmm`" in reversal[0]
    # the interaction that agrees with the average and the non-significant one are not listed
    assert not any("hand wave" in s or "rocket" in s for s in sentences)


def test_no_difference_is_worded_as_such_and_local_wins_are_kept(stats):
    sentences = claims.paired_claims(stats, "position MSE")
    avg = [s for s in sentences if "`position_only` and `hsmm` do not differ" in s]
    assert len(avg) == 1 and "p = 0.3" in avg[0]
    local = [s for s in sentences if "parachute" in s]
    assert len(local) == 1 and not local[0].startswith("Reversal")
    assert "`position_only` has the lower" in local[0]


def test_the_test_over_demonstrations_is_quoted_when_the_table_has_it(stats):
    stats["p_demos"] = 0.0312
    sentences = claims.paired_claims(stats, "position MSE")
    assert all("over test demonstrations p = 0.031" in s for s in sentences)


def test_a_table_without_paired_columns_is_named(stats):
    with pytest.raises(claims.MissingColumns, match="ci_low"):
        claims.paired_claims(stats.drop(columns=["ci_low"]), "position MSE")


def test_accuracy_claims_quote_ci_and_reference():
    acc = pd.DataFrame([
        {"classifier": "majority_vote", "fraction": 0.6, "interaction": "overall",
         "mean": 0.976, "ci_low": 0.91, "ci_high": 0.995},
        {"classifier": "majority_vote", "fraction": 0.6, "interaction": "handshake",
         "mean": 1.0, "ci_low": 1.0, "ci_high": 1.0},
        {"classifier": "majority_vote", "fraction": 0.1, "interaction": "overall",
         "mean": 0.5, "ci_low": 0.3, "ci_high": 0.7}])
    (sentence,) = claims.accuracy_claims(acc, [0.6], {0.6: 98.5}, "majority vote")
    assert "97.6 % (95 % CI 91.0-99.5 %)" in sentence
    assert "the paper reports 98.5 % (majority vote)" in sentence


def test_selection_at_the_edge_of_the_grid_is_said():
    rows = []
    for k, bic_a, bic_b in ((2, 10.0, 10.0), (4, 5.0, 3.0), (8, 1.0, 4.0)):
        rows += [{"interaction": "a", "n_states": k, "metric": "bic", "value": bic_a},
                 {"interaction": "b", "n_states": k, "metric": "bic", "value": bic_b}]
    (sentence,) = claims.selection_edge_claims(pd.DataFrame(rows))
    assert "inside the grid for b (4)" in sentence
    assert "at the largest tested number for a (8), so its optimum may lie beyond" in sentence


def _section(markdown: str, title: str) -> str:
    match = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## )", markdown, re.S | re.M)
    return match.group(1) if match else ""


def test_readme_results_quote_the_committed_reports_key_results():
    """Every number of README's results paragraph appears in the report's key results."""
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    report = REPO / "reports" / "report.md"
    key = _section(report.read_text(encoding="utf-8"), "Key results")
    if not key:
        pytest.skip("the committed report has no Key results section yet")
    results = _section(readme, "Results")
    numbers = re.findall(r"(?<![\w.])\d+\.\d+(?:e-?\d+)?", results)
    assert numbers, "README's results paragraph quotes no number"
    missing = [n for n in numbers if n not in key]
    assert not missing, f"README quotes numbers the key results do not hold: {missing}"


def _placement_tests():
    rows = []
    for offset, winner in ((0.0, "hard_coded"), (-0.45, "hsmm_ik"), (-0.6, "none")):
        rows.append({"height_offset": offset, "human_distance": 0.75, "metric": "distance_mean",
                     "A": "hsmm_ik", "B": "hard_coded", "n": 8, "mean_A": 0.07, "mean_B": 0.26,
                     "mean_diff": -0.19, "p_holm": 0.001 if winner != "none" else 0.4,
                     "winner": winner})
    return pd.DataFrame(rows)


def test_placement_claims_name_the_winner_with_both_means():
    (sentence,) = claims.placement_claims(_placement_tests(), {"height_offset": -0.45,
                                                               "human_distance": 0.75},
                                          ["distance_mean"], {"distance_mean": "Distance"})
    assert sentence.startswith("Distance: `hsmm_ik` wins: `hsmm_ik` 0.07 vs `hard_coded` 0.26")
    assert "n = 8 demos" in sentence and "Holm p = 0.001" in sentence


def test_wins_are_counted_at_reachable_and_unreachable_placements_apart():
    feasibility = pd.DataFrame({"height_offset": [0.0, -0.45, -0.6],
                                "human_distance": [0.75] * 3,
                                "reach_feasibility": [0.1, 0.96, 0.9]})
    (sentence,) = claims.placement_win_claims(_placement_tests(), feasibility,
                                              ["distance_mean"])
    assert "reachable 1 / 0 / 1 of 2" in sentence
    assert "unreachable 0 / 1 / 0 of 1" in sentence
