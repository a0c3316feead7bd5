"""The ``sim`` config group of the ``pepper_trials`` experiment (no pybullet import, so the
CLI can register it cheaply)."""

from dataclasses import dataclass, field

CONTROLLERS = ("hard_coded", "hsmm", "hsmm_ik")
CONTACT_INTERACTIONS = ("handshake", "rocket_fist_bump", "parachute_fist_bump")


@dataclass
class PepperTrialsConfig:
    """The ``sim`` config group (registered as ``sim/pepper_trials_schema``)."""

    controllers: list[str] = field(default_factory=lambda: list(CONTROLLERS))
    control_rate_hz: float = 100.0
    physics_rate_hz: float = 240.0
    # where the human's body frame sits (see hsmm_study.sim.scene.HumanPlacement), metres
    distance: float = 0.85
    lateral: float = -0.08
    collar_height: float = 1.45
    hand_length: float = 0.08
    # one set of trials per offset: lowered to suit Pepper, and the natural height (0)
    height_offsets: list[float] = field(default_factory=lambda: [-0.55, 0.0])
    # null: the whole demonstration
    max_seconds: float | None = None
    interactions: list[str] | None = None
    max_test_demos: int | None = None
    # HSMM controller: first-order low-pass time constant of the command (s); 0: none
    smoothing_s: float = 0.0
    # HSMM+IK: automatic contact states (within contact_margin m of the closest approach),
    # only for these interactions; contact_states overrides them per interaction
    contact_interactions: list[str] = field(default_factory=lambda: list(CONTACT_INTERACTIONS))
    contact_margin: float = 0.1
    contact_states: dict[str, list[int]] = field(default_factory=dict)
    ik_damping: float = 0.02
    ik_posture_weight: float = 1e-4
    ik_n_iter: int = 20
    # IK only while the filter's probability of the contact states is at least this
    ik_min_contact_weight: float = 0.05
    # baseline: start when the human's hand moved this far (m); null: at t = 0
    start_displacement: float | None = 0.05
    baseline_reach_s: float = 1.0
    # metrics
    contact_distance: float = 0.1
    extension_fraction: float = 0.8
    # low-pass cut-off (Hz) of the executed hand path before its jerk measure
    jerk_cutoff_hz: float = 10.0
    # figures: one trial (null: the first handshake test demo, else the first test demo)
    figures: bool = True
    figure_demo: str | None = None
    n_frames_in_strip: int = 5
    image_width: int = 320
    image_height: int = 240


CONFIG_SCHEMA = PepperTrialsConfig
