# One raw NuiSI session (two Nuitrack text files) cut into segments ([start, stop) frames;
# default: the rocket session's published segments).
# Keys and defaults: hsmm_study.data.nuisi.NuisiRawDatasetConfig.
defaults:
  - /schema/dataset/nuisi_raw@_here_
  - _self_

name: nuisi_raw
