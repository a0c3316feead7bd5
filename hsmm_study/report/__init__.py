"""hsmm_study.report"""
