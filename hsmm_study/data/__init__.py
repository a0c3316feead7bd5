"""hsmm_study.data"""
