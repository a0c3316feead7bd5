"""Write ``interactions.csv``, a small template of the tidy format, from the synthetic generator.

Run from the repository root: ``.venv/bin/python examples/tidy/make_example.py``.
"""

from pathlib import Path

from hsmm_study.data.synthetic import generate_synthetic
from hsmm_study.data.tidy import write_tidy


def main(path: Path | None = None) -> Path:
    """Write the template to ``path`` (default: ``interactions.csv`` beside this script)."""
    dataset = generate_synthetic(n_demos_per_interaction=2, random_state=2024)
    # Keep the template small: the wrists only, every demo at most 60 frames.
    demos = []
    for demo in dataset:
        keep = slice(0, min(demo.n_frames, 60))
        demos.append(
            demo.replace(
                leader=demo.leader[keep, 6:9],
                follower=demo.follower[keep, 6:9],
                leader_columns=demo.leader_columns[6:9],
                follower_columns=demo.follower_columns[6:9],
                segments=None,
            )
        )
    target = path or Path(__file__).with_name("interactions.csv")
    return write_tidy(dataset.with_demos(demos), target, float_format="%.4f")


if __name__ == "__main__":
    main()
