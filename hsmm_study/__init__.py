"""hsmm-study: HSMM learning of two-person social interactions."""
