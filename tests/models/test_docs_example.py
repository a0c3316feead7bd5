"""The end-to-end example that opens docs/models.md runs, and does what it says."""

import contextlib
import io
import re
from pathlib import Path

import numpy as np

DOC = Path(__file__).resolve().parents[2] / "docs" / "models.md"
HEADING = "## From data to a prediction and a classification"


def example_code() -> str:
    """The first ``python`` block after the example's heading."""
    text = DOC.read_text(encoding="utf-8")
    assert HEADING in text, f"{DOC} lost its heading {HEADING!r}"
    block = re.search(r"```python\n(.*?)```", text[text.index(HEADING):], re.DOTALL)
    assert block, f"no python block after {HEADING!r} in {DOC}"
    return block.group(1)


def test_the_example_is_short_and_uses_public_imports():
    code = example_code()
    assert len(code.strip().splitlines()) < 20
    imports = [line for line in code.splitlines() if "hsmm_study" in line]
    assert len(imports) == 3
    for line in imports:  # a package's exports, no submodule, no private name
        assert re.fullmatch(r"from hsmm_study\.(data|models|interaction) import [A-Za-z][\w, ]*",
                            line), line


def test_the_example_predicts_the_follower_and_classifies_half_a_demo():
    namespace: dict = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(example_code(), str(DOC), "exec"), namespace)
    obs, demo, prediction = namespace["obs"], namespace["demo"], namespace["prediction"]
    T = demo.shape[0]
    assert prediction.mean.shape == (T, obs.follower_dims.size)
    assert prediction.covariance.shape == (T, obs.follower_dims.size, obs.follower_dims.size)
    assert out.getvalue().splitlines() == [str((T, obs.follower_dims.size)), "handshake"]
    assert namespace["label"] == "handshake"  # the true interaction of the demo
    # the prediction follows the held-out follower: it beats the training mean by far
    truth = demo[:, obs.follower_dims][:, obs.follower_position_dims]
    predicted = prediction.mean[:, obs.follower_position_dims]
    train = np.vstack(obs.train["handshake"])[:, obs.follower_dims][:, obs.follower_position_dims]
    error = np.sqrt(np.mean((predicted - truth) ** 2))
    baseline = np.sqrt(np.mean((train.mean(axis=0) - truth) ** 2))
    assert error < 0.5 * baseline
