"""hsmm_study.interaction"""
