"""The sim config's placement sweep and its validation without an experiment run."""

import pytest

from hsmm_study.config_rules import validate_config
from hsmm_study.sim.config import PepperTrialsConfig, main_placement, placements


def validate(sim: PepperTrialsConfig) -> None:
    validate_config(sim, prefix="sim")


def test_the_main_condition_comes_first_and_the_sweep_is_the_product():
    sim = PepperTrialsConfig(height_offsets=[-0.55, 0.0, -0.2], distances=[0.7, 0.85, 1.0])
    sweep = placements(sim)
    assert sweep[0] == main_placement(sim) == (0.0, 0.85)
    assert len(sweep) == len(set(sweep)) == 9
    assert set(sweep) == {(h, d) for h in (-0.55, 0.0, -0.2) for d in (0.7, 0.85, 1.0)}
    # without distances the sweep is over heights at `distance`
    assert placements(PepperTrialsConfig(height_offsets=[-0.3], distance=0.9)) == [(-0.3, 0.9)]


def test_the_defaults_and_the_shipped_group_are_valid():
    validate(PepperTrialsConfig())
    validate(PepperTrialsConfig(height_offsets=[0.0, -0.2, -0.4, -0.55],
                                distances=[0.7, 0.85, 1.0]))


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ({"lateral": 2.0}, r"sim\.lateral must be in \[-1, 1\] m, found 2\.0"),
        ({"palm_offset": -0.01}, r"sim\.palm_offset must be in \[0, 0\.2\] m"),
        ({"ik_n_iter": 2.5}, r"sim\.ik_n_iter must be an integer, found 2\.5"),
        ({"distances": []}, r"sim\.distances must list at least one distance"),
        ({"height_offsets": [0.0, 0.0]}, r"sim\.height_offsets lists an offset twice"),
        ({"interactions": ["clap"]}, r"sim\.interactions\[0\] must be one of \['hand_wave', "
                                     r"'handshake', .*\], found 'clap'"),
        ({"contact_states": {"handshake": [-1]}},
         r"sim\.contact_states\.handshake\[0\] must be >= 0, found -1"),
        ({"ik_damping": 0.0, "ik_posture_weight": 0.0}, r"must not both be 0"),
        ({"control_rate_hz": float("nan")}, r"sim\.control_rate_hz must be finite"),
        ({"ik_standoff": -0.07}, r"sim\.ik_standoff must be in \[0, 0\.3\] m"),
        ({"human": "mirror"}, r"sim\.human.* found 'mirror'"),
        ({"human_gain": 1.5}, r"sim\.human_gain must be in \[0, 1\]"),
        ({"human_delay_s": -0.1}, r"sim\.human_delay_s must be in \[0, 2\] s"),
        ({"human_max_correction": 0.6}, r"sim\.human_max_correction must be in \[0, 0\.5\] m"),
        ({"tracking_latency_frames": -1}, r"sim\.tracking_latency_frames must be in \[0, 30\]"),
        ({"tracking_noise_m": 0.2}, r"sim\.tracking_noise_m must be in \[0, 0\.1\] m"),
    ],
)
def test_more_bad_values_name_the_key_and_the_range(override, message):
    with pytest.raises(ValueError, match=message):
        validate(PepperTrialsConfig(**override))
