"""Simulated user studies: latent ratings with participant random effects, thresholded.

The latent score of participant p, condition c, trial t and item i is
``centre + item_offset[i] + u_p + v_pi + effects[c] + item_effects[i][c] + e_pcti`` with
``u_p ~ N(0, participant_sd)``, ``v_pi ~ N(0, participant_item_sd)`` and
``e ~ N(0, noise_sd)``; it is cut onto the Likert scale at ``thresholds`` (by default
halfway between neighbouring scale points, so the latent scale is in scale points).
The would-repeat answer is yes with probability
``logistic(repeat_intercept + repeat_effects[c] + repeat_loading * u_p)``.
Run ``python -m hsmm_study.study.simulate --help`` to write a simulated study as CSVs.
"""

from __future__ import annotations

import argparse
import logging
import shlex
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from hsmm_study.results import atomic_write_csv, atomic_write_text

logger = logging.getLogger(__name__)

#: The seven post-trial items of the reference study.
DEFAULT_ITEMS = ("pleasantness", "naturalness", "friendliness", "fun", "interactiveness",
                 "satisfaction", "connection")
DEFAULT_CONDITIONS = ("hsmm", "hard_coded")
DEFAULT_INTERACTIONS = ("handshake", "rocket_fist_bump")


class SimulatedStudy(NamedTuple):
    """The three tables of a simulated study, in the CSV formats of ``schema``."""

    ratings: pd.DataFrame
    repeat: pd.DataFrame
    participants: pd.DataFrame


def _rng(random_state) -> np.random.Generator:
    return random_state if isinstance(random_state, np.random.Generator) else \
        np.random.default_rng(random_state)


def default_thresholds(scale_min: int, scale_max: int) -> np.ndarray:
    """Cut points halfway between neighbouring scale points."""
    return np.arange(scale_min, scale_max) + 0.5


def simulate_study(
    n_participants: int = 14,
    *,
    conditions: Sequence[str] = DEFAULT_CONDITIONS,
    items: Sequence[str] = DEFAULT_ITEMS,
    n_trials: int = 2,
    effects: Mapping[str, float] | None = None,
    item_effects: Mapping[str, Mapping[str, float]] | None = None,
    participant_sd: float = 0.8,
    participant_item_sd: float = 0.4,
    noise_sd: float = 0.7,
    item_sd: float = 0.4,
    scale_min: int = 1,
    scale_max: int = 7,
    thresholds: Sequence[float] | None = None,
    interactions: Sequence[str] = DEFAULT_INTERACTIONS,
    repeat_intercept: float = 0.3,
    repeat_effects: Mapping[str, float] | None = None,
    repeat_loading: float = 1.0,
    n_excluded: int = 0,
    random_state: int | np.random.Generator | None = None,
) -> SimulatedStudy:
    """Draw one simulated within-subject study (see the module docstring for the model).

    ``effects`` shifts a condition on every item, ``item_effects[item][condition]`` on one
    item (latent units = scale points). ``n_excluded`` extra participants are marked
    ``included=no`` and rate the first trial only, as a participant who broke off would.
    """
    conditions, items = list(conditions), list(items)
    if n_participants < 2:
        raise ValueError(f"n_participants must be >= 2; found {n_participants}")
    if len(conditions) < 2:
        raise ValueError(f"conditions must name at least two conditions; found {conditions}")
    if n_trials < 1:
        raise ValueError(f"n_trials must be >= 1; found {n_trials}")
    for name, mapping, known in (("effects", effects or {}, conditions),
                                 ("item_effects", item_effects or {}, items),
                                 ("repeat_effects", repeat_effects or {}, conditions)):
        unknown = sorted(set(mapping) - set(known))
        if unknown:
            raise ValueError(f"{name} names unknown keys {unknown}; expected some of {known}")
    cuts = default_thresholds(scale_min, scale_max) if thresholds is None else \
        np.asarray(thresholds, dtype=float)
    if cuts.shape != (scale_max - scale_min,) or np.any(np.diff(cuts) <= 0):
        raise ValueError(f"thresholds must be {scale_max - scale_min} increasing cut points for "
                         f"the scale {scale_min}..{scale_max}; found {cuts.tolist()}")
    rng = _rng(random_state)
    n_total = n_participants + n_excluded
    ids = [f"P{k + 1:02d}" for k in range(n_total)]
    shift = np.array([[(effects or {}).get(c, 0.0) + (item_effects or {}).get(i, {}).get(c, 0.0)
                       for i in items] for c in conditions])          # (C, I)
    centre = (scale_min + scale_max) / 2
    item_offset = rng.normal(0.0, item_sd, size=len(items))
    u = rng.normal(0.0, participant_sd, size=n_total)
    v = rng.normal(0.0, participant_item_sd, size=(n_total, len(items)))
    latent = (centre + item_offset[None, None, None, :] + u[:, None, None, None]
              + v[:, None, None, :] + shift[None, :, None, :]
              + rng.normal(0.0, noise_sd, size=(n_total, len(conditions), n_trials, len(items))))
    ratings = scale_min + np.searchsorted(cuts, latent, side="right")
    logits = (repeat_intercept + np.array([(repeat_effects or {}).get(c, 0.0)
                                           for c in conditions])[None, :, None]
              + repeat_loading * u[:, None, None])
    answers = rng.random(size=(n_total, len(conditions), n_trials)) < 1 / (1 + np.exp(-logits))
    interaction_of = [interactions[k % len(interactions)] for k in range(n_total)]

    p_idx, c_idx, t_idx, i_idx = np.meshgrid(np.arange(n_total), np.arange(len(conditions)),
                                             np.arange(n_trials), np.arange(len(items)),
                                             indexing="ij")
    rating_table = pd.DataFrame({
        "participant": np.array(ids)[p_idx.ravel()],
        "interaction": np.array(interaction_of)[p_idx.ravel()],
        "condition": np.array(conditions)[c_idx.ravel()],
        "trial": t_idx.ravel() + 1,
        "item": np.array(items)[i_idx.ravel()],
        "rating": ratings.ravel().astype(int),
    })
    p_r, c_r, t_r = np.meshgrid(np.arange(n_total), np.arange(len(conditions)),
                                np.arange(n_trials), indexing="ij")
    repeat_table = pd.DataFrame({
        "participant": np.array(ids)[p_r.ravel()],
        "condition": np.array(conditions)[c_r.ravel()],
        "trial": t_r.ravel() + 1,
        "would_repeat": np.where(answers.ravel(), "yes", "no"),
    })
    excluded = set(ids[n_participants:])
    broke_off = rating_table["participant"].isin(excluded) & (rating_table["trial"] > 1)
    rating_table = rating_table[~broke_off].reset_index(drop=True)
    repeat_table = repeat_table[~(repeat_table["participant"].isin(excluded)
                                  & (repeat_table["trial"] > 1))].reset_index(drop=True)
    participants = pd.DataFrame({
        "participant": ids,
        "included": ["no" if p in excluded else "yes" for p in ids],
        "age": np.clip(np.round(rng.normal(24.0, 3.0, size=n_total)), 18, None).astype(int),
        "gender": rng.choice(["female", "male"], size=n_total, p=[0.3, 0.7]),
        "education": rng.choice(["bachelor", "master", "doctorate"], size=n_total,
                                p=[0.4, 0.45, 0.15]),
        "robot_experience": rng.integers(1, 8, size=n_total),
        "attitude_humanoids": rng.integers(3, 8, size=n_total),
        "openness_physical": rng.integers(3, 8, size=n_total),
        "extraversion": rng.integers(1, 6, size=n_total),
    })
    return SimulatedStudy(rating_table, repeat_table, participants)


def write_study(study: SimulatedStudy, folder: str | Path, *, command: str, seed: int,
                parameters: Mapping[str, object] | None = None) -> Path:
    """Write ``ratings.csv``, ``repeat.csv``, ``participants.csv`` and a README naming
    the generating command, seed and ``parameters`` into ``folder``."""
    folder = Path(folder)
    atomic_write_csv(study.ratings, folder / "ratings.csv")
    atomic_write_csv(study.repeat, folder / "repeat.csv")
    atomic_write_csv(study.participants, folder / "participants.csv")
    n_in = int((study.participants["included"] == "yes").sum())
    readme = (
        "# SIMULATED user study (not real participants)\n\n"
        "Every value in these CSVs was drawn by `hsmm_study.study.simulate.simulate_study`; "
        "no person took part.\n\n"
        f"- generated with: `{command}`\n"
        f"- seed: {seed}\n"
        f"- participants: {len(study.participants)} recruited, {n_in} included, "
        f"{len(study.participants) - n_in} marked `included=no`\n"
        f"- conditions: {list(dict.fromkeys(study.ratings['condition']))}; "
        f"items: {list(dict.fromkeys(study.ratings['item']))}; "
        f"trials per condition: {int(study.ratings['trial'].max())}\n"
    )
    for name, value in (parameters or {}).items():
        readme += f"- {name}: {value}\n"
    atomic_write_text(folder / "README.md", readme)
    logger.info("wrote simulated study to %s", folder)
    return folder


def _parse_mapping(pairs: Sequence[str], option: str) -> dict[str, float]:
    mapping = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep:
            raise ValueError(f"{option} expects NAME=VALUE; found {pair!r}")
        mapping[name] = float(value)
    return mapping


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: write a simulated study (the shipped example uses the defaults)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="folder for the three CSVs")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--participants", type=int, default=14)
    parser.add_argument("--excluded", type=int, default=1)
    parser.add_argument("--trials", type=int, default=2)
    parser.add_argument("--scale-min", type=int, default=1)
    parser.add_argument("--scale-max", type=int, default=7)
    parser.add_argument("--effect", nargs="*", default=["hsmm=0.3"],
                        help="CONDITION=SHIFT on every item, in scale points")
    parser.add_argument("--repeat-effect", nargs="*", default=["hsmm=-0.2"],
                        help="CONDITION=SHIFT of the would-repeat log-odds")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    effects = _parse_mapping(args.effect, "--effect")
    repeat_effects = _parse_mapping(args.repeat_effect, "--repeat-effect")
    study = simulate_study(args.participants, n_trials=args.trials, effects=effects,
                           repeat_effects=repeat_effects, scale_min=args.scale_min,
                           scale_max=args.scale_max, n_excluded=args.excluded,
                           random_state=args.seed)
    shown = list(argv) if argv is not None else sys.argv[1:]
    command = "python -m hsmm_study.study.simulate " + shlex.join(shown)
    parameters = {"scale": f"{args.scale_min}..{args.scale_max}",
                  "condition effects on every item (scale points)": effects,
                  "would-repeat log-odds effects": repeat_effects,
                  "other settings": "the defaults of simulate_study"}
    write_study(study, args.out, command=command, seed=args.seed, parameters=parameters)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
