"""hsmm_study.sim"""
