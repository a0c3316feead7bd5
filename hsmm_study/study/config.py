"""The ``study`` config group of the ``study_analysis`` experiment (light to import)."""

from dataclasses import dataclass, field

from hsmm_study.config_rules import Range, probability, rule

#: Companion-file value meaning "the file of that name beside ratings.csv, when present".
AUTO = "auto"
EXAMPLE_DIR = "examples/study/simulated"


@dataclass
class StudyConfig:
    """The ``study`` config group (stored as ``schema/study/study_analysis``)."""

    ratings: str = f"{EXAMPLE_DIR}/ratings.csv"
    repeat: str | None = AUTO
    participants: str | None = AUTO
    scale_min: int = 1
    scale_max: int = 7
    # Expected design; null: the values found in ratings.csv.
    conditions: list[str] | None = None
    items: list[str] | None = None
    trials: list[int] | None = None
    # Scale name -> its items, for Cronbach's alpha.
    scales: dict[str, list[str]] = field(default_factory=dict)
    # A per-participant column of ratings.csv (e.g. interaction) for a mixed ANOVA; null: none.
    mixed_between: str | None = None
    # Sums of squares of the mixed ANOVA: 2 (pingouin's, afex type = 2) or 3 (afex's and
    # SPSS's default); they differ only for the within factor with unequal group sizes.
    anova_ss_type: int = rule(2, range=Range(2, 3, text="2 or 3 (Type II or III sums of "
                                                        "squares)"))
    alpha: float = probability(0.05)
    likert: bool = True


CONFIG_SCHEMA = StudyConfig
