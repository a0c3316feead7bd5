"""hsmm_study.models"""
