"""The experiments: one module per experiment with ``run(cfg, output_dir) -> DataFrame``.

``hsmm-study experiment=<name>`` runs ``hsmm_study.experiments.<name>``; see
``docs/experiments.md`` for each experiment, its command and the files it writes.
"""
