# Bütepage human-human CSVs: set root (folder with p1/ and p2/) and rate_hz (the CSVs'
# frame rate; the files do not state it).
# Keys and defaults: hsmm_study.data.buetepage.BuetepageHHDatasetConfig.
defaults:
  - /schema/dataset/buetepage_hh@_here_
  - _self_

name: buetepage_hh
