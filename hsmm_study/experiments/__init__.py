"""The experiments: one module per experiment with ``run(cfg, output_dir) -> DataFrame``.

``hsmm-study experiment=<name>`` runs the ``EXPERIMENT`` entry of the module that declares
it (found by :mod:`hsmm_study.experiments.registry`) through ``jobs.run_job``; see
``docs/experiments.md`` for each experiment, its command and the files it writes. Shared by
the experiments: ``loading`` (config to observations), ``metrics``, ``statistics`` and
``runner`` (seeded parallel repeats, tidy rows).
"""
