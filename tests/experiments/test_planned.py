"""Repeats split into tasks (issue 19): each distinct fit once per run, the same numbers as
the repeats computed one by one from the protocol."""

import dataclasses

import numpy as np
import pandas as pd
import pytest

from hsmm_study.data.observations import batch_sequences, draw_batch
from hsmm_study.experiments import classifier_accuracy, loading, metrics, model_comparison, runner
from hsmm_study.interaction.classification import classify_prefixes
from hsmm_study.interaction.fitting import fit_model, n_states_for


def _toy_plan(repeat, rng, offset):
    keys = [int(k) for k in rng.integers(0, 3, size=2)]
    return keys, keys


_CALLS = []  # the keys _toy_work computed in this process


def _toy_work(key, offset):
    _CALLS.append(key)
    return key * 10 + offset


def _toy_assemble(repeat, keys, results, offset):
    return repeat, [results[k] for k in keys]


_TOY = runner.Planned(_toy_plan, _toy_work, _toy_assemble)


def test_planned_repeats_run_each_distinct_task_once_and_equal_repeats_one_by_one():
    _CALLS.clear()
    outputs = runner.run_planned(_TOY, 6, seed=3, n_jobs=1, args=(1,))
    assert len(_CALLS) == len(set(_CALLS)) <= 3  # 6 repeats x 2 draws of 3 keys: once each
    seeds = runner.repeat_seeds(3, 6)
    assert outputs == [_TOY.one_repeat(r, np.random.default_rng(s), 1)
                       for r, s in enumerate(seeds)]
    with pytest.raises(ValueError, match="repeats must be >= 1"):
        runner.run_planned(_TOY, 0, seed=1, n_jobs=1, args=(1,))
    with pytest.raises(ValueError, match="n_jobs must be .* found 0"):
        runner.run_planned(_TOY, 2, seed=1, n_jobs=0, args=(1,))


@pytest.mark.slow
def test_planned_repeats_do_not_depend_on_n_jobs():
    serial = runner.run_planned(_TOY, 8, seed=5, n_jobs=1, args=(2,))
    assert runner.run_planned(_TOY, 8, seed=5, n_jobs=2, args=(2,)) == serial


def test_task_chunks_cover_every_task_once_costliest_first():
    costs = [float(c) for c in np.random.default_rng(0).exponential(size=200)] + [50.0]
    keys = list(range(len(costs)))
    chunks = runner.task_chunks(keys, costs, n_workers=2)
    assert sorted(k for chunk in chunks for k in chunk) == keys
    assert chunks[0][0] == 200  # the costliest task starts first
    totals = [sum(costs[k] for k in chunk) for chunk in chunks]
    assert totals[0] >= sum(costs) / 4 and totals[-1] < totals[0] / 10  # chunks shrink
    assert len(chunks) <= 2 * runner.MAX_CHUNKS_PER_WORKER + 1
    assert runner.task_chunks(["a", "b"], [0.0, 0.0], 2) == [["a"], ["b"]]  # no costs: 1 each
    with pytest.raises(ValueError, match="costs must be >= 0, found -1"):
        runner.task_chunks(["a"], [-1.0], 2)


def _tiny(tiny_config, experiment, *overrides):
    """The config and observations; 4 training demos per interaction, batches of 3: 4
    distinct batches, so 5 repeats draw some batch again."""
    cfg = tiny_config(f"experiment={experiment}", "repeats=5", "experiment.batch_size=3",
                      "model.n_iter=2", *overrides)
    return cfg, loading.load_observations(cfg, velocity=True)[1]


def _counting(monkeypatch, module):
    calls = []
    fit = module.fit_model

    def counted(model_cfg, kind, sequences, *args, **kwargs):
        calls.append((kind, tuple(id(s) for s in sequences)))
        return fit(model_cfg, kind, sequences, *args, **kwargs)

    monkeypatch.setattr(module, "fit_model", counted)
    return calls


def test_fits_do_not_depend_on_their_random_state(tiny_config):
    """What lets a run fit a batch drawn by several repeats once: a fit is a function of the
    data and the config (the seed only seeds sampling)."""
    cfg = tiny_config("experiment=model_comparison", "model.n_iter=3")
    _, obs = loading.load_observations(cfg, velocity=True)
    train = obs.train["handshake"][:3]
    for kind in ("hsmm", "hmm"):
        a, b = (fit_model(cfg.model, kind, train, 3, seed, feature_variance=obs.feature_variance)
                for seed in (1, 2**31 - 1))
        for field in dataclasses.fields(a):
            np.testing.assert_array_equal(getattr(a, field.name), getattr(b, field.name),
                                          err_msg=field.name)


def test_model_comparison_fits_each_batch_once_and_matches_the_protocol(tiny_config,
                                                                       monkeypatch):
    cfg, obs = _tiny(tiny_config, "model_comparison")
    calls = _counting(monkeypatch, model_comparison)
    approaches = ["hsmm", "single_model"]
    outputs = runner.run_planned(model_comparison.REPEAT, 5, int(cfg.seed), 1,
                                 args=(cfg, obs, obs, approaches))
    assert len(calls) == len(set(calls)) < 5 * 5  # 4 interactions + 1 single model per repeat
    results = pd.DataFrame([row for rows, _ in outputs for row in rows])
    position = results[results["metric"] == "mse_position"].set_index(
        ["approach", "interaction", "repeat"])["value"]
    assert len(position) == 5 * 4 * 2
    n_single = sum(n_states_for(cfg.model, n) for n in obs.interactions)
    for repeat, seed in enumerate(runner.repeat_seeds(int(cfg.seed), int(cfg.repeats))):
        rng = np.random.default_rng(seed)
        batches = {n: batch_sequences(obs, n, draw_batch(obs, n, 3, rng))
                   for n in obs.interactions}
        single = fit_model(cfg.model, "hsmm", [s for n in obs.interactions for s in batches[n]],
                           n_single, repeat, feature_variance=obs.feature_variance)
        for name in obs.interactions:
            own = fit_model(cfg.model, "hsmm", batches[name], n_states_for(cfg.model, name),
                            repeat, feature_variance=obs.feature_variance)
            for approach, params in (("hsmm", own), ("single_model", single)):
                pairs = [(metrics.predict(params, s, obs), s[:, obs.follower_dims])
                         for s in obs.test[name]]
                assert position[approach, name, repeat] == metrics.pooled_mse(
                    pairs, obs.follower_position_dims), (approach, name, repeat)


def test_classifier_fits_each_batch_once_and_matches_the_protocol(tiny_config, monkeypatch):
    cfg, obs = _tiny(tiny_config, "classifier_accuracy", "experiment.fractions=[0.3,0.8]")
    calls = _counting(monkeypatch, classifier_accuracy)
    outputs = runner.run_planned(classifier_accuracy.REPEAT, 5, int(cfg.seed), 1,
                                 args=(cfg, obs))
    assert len(calls) == len(set(calls)) < 5 * 4
    results = pd.DataFrame([row for rows, _ in outputs for row in rows])
    expected_rows, expected_decisions = [], []
    for repeat, seed in enumerate(runner.repeat_seeds(int(cfg.seed), int(cfg.repeats))):
        rng = np.random.default_rng(seed)
        model_seed = int(rng.integers(2**31))  # the protocol draws the model seed first
        models = {n: fit_model(cfg.model, "hsmm", batch_sequences(obs, n, draw_batch(
            obs, n, 3, rng)), n_states_for(cfg.model, n), model_seed,
            feature_variance=obs.feature_variance) for n in obs.interactions}
        for truth, seqs in obs.test.items():
            for demo, seq in enumerate(seqs):
                table = classify_prefixes(models, seq[:, obs.leader_dims], [0.3, 0.8],
                                          leader_dims=obs.leader_dims)
                expected_decisions.append(table.assign(truth=truth, demo=demo, repeat=repeat))
    decisions = pd.concat(expected_decisions, ignore_index=True)
    written = pd.concat([d for _, d in outputs], ignore_index=True)
    assert written["predicted"].tolist() == decisions["label"].tolist()
    columns = ["repeat", "classifier", "fraction", "truth", "demo"]
    assert written[columns].astype(str).equals(decisions[columns].astype(str))
    decisions["correct"] = decisions["label"] == decisions["truth"]
    for (repeat, classifier, fraction), block in decisions.groupby(
            ["repeat", "classifier", "fraction"]):
        for name, sub in [*block.groupby("truth"), ("overall", block)]:
            expected_rows.append(((repeat, classifier, fraction, name), sub["correct"].mean()))
    accuracy = results[results["metric"] == "accuracy"].set_index(
        ["repeat", "classifier", "fraction", "interaction"])["value"]
    assert len(accuracy) == len(expected_rows)
    for key, value in expected_rows:
        assert accuracy[key] == value, key
