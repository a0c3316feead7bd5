"""hsmm_study.study"""
