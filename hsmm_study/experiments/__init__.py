"""hsmm_study.experiments"""
