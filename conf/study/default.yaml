# The user-study analysis (keys: hsmm_study.study.config.StudyConfig).
# Default input: the shipped SIMULATED example study; paths are relative to the working
# directory. repeat/participants: auto = repeat.csv / participants.csv beside the ratings
# file when present; null = none.
defaults:
  - /schema/study/study_analysis@_here_
  - _self_

ratings: examples/study/simulated/ratings.csv
repeat: auto
participants: auto
scale_min: 1
scale_max: 7
conditions: null     # null: the conditions found in ratings.csv (in order of appearance)
items: null
trials: null
scales: {}           # e.g. {social: [friendliness, connection]} for Cronbach's alpha
mixed_between: null  # e.g. interaction: mixed ANOVA with the interaction type between
anova_ss_type: 2     # mixed ANOVA sums of squares: 2 (pingouin, afex type=2) or 3 (afex/SPSS default)
alpha: 0.05
likert: true
