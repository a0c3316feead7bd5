"""Column names of the three questionnaire CSVs and the validated study they become."""

from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

#: ``ratings.csv``: one row per rating (long format).
RATINGS_COLUMNS = ("participant", "interaction", "condition", "trial", "item", "rating")
#: ``repeat.csv``: one yes/no answer per participant, condition and trial.
REPEAT_COLUMNS = ("participant", "condition", "trial", "would_repeat")
#: ``participants.csv``: at least these two; every further column is a demographic variable.
PARTICIPANTS_COLUMNS = ("participant", "included")

#: Accepted spellings of a yes/no answer (case-insensitive) and their boolean value.
YES_NO = {"yes": True, "no": False, "y": True, "n": False, "true": True, "false": False,
          "1": True, "0": False}


@dataclass(frozen=True)
class StudyData:
    """A validated study: tidy tables restricted to the included participants.

    ``ratings`` has the ``RATINGS_COLUMNS`` (``trial`` and ``rating`` as int, one row per
    participant, condition, trial and item); ``repeat`` has ``REPEAT_COLUMNS`` with a
    boolean ``would_repeat`` (or is None); ``participants`` holds the included participants'
    demographic columns (or is None). ``excluded`` names the participants dropped because
    ``participants.csv`` marks them as not included.
    """

    ratings: pd.DataFrame
    conditions: tuple[str, ...]
    items: tuple[str, ...]
    trials: tuple[int, ...]
    scale_min: int
    scale_max: int
    repeat: pd.DataFrame | None = None
    participants: pd.DataFrame | None = None
    excluded: tuple[str, ...] = field(default_factory=tuple)

    @property
    def participant_ids(self) -> tuple[str, ...]:
        """The included participants, sorted."""
        return tuple(sorted(self.ratings["participant"].unique()))
