"""The ``sim`` config group of the ``pepper_trials`` experiment with its value rules (no
pybullet import, so the CLI can register it cheaply). The rules sit in the field metadata
(:mod:`hsmm_study.config_rules`) and :func:`hsmm_study.config_rules.validate_config` checks them."""

from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

from hsmm_study.config_rules import Range, fraction, rule

CONTROLLERS = ("hard_coded", "hsmm", "hsmm_ik")
CONTACT_INTERACTIONS = ("handshake", "rocket_fist_bump", "parachute_fist_bump")
_INTERACTIONS = ("hand_wave", *CONTACT_INTERACTIONS)
#: Where the human's collar may be (m above the floor) after its height offset.
COLLAR_RANGE = (0.5, 2.2)

Controller = StrEnum("Controller", [(c, c) for c in CONTROLLERS], module=__name__)
SimInteraction = StrEnum("SimInteraction", [(i, i) for i in _INTERACTIONS], module=__name__)
ContactInteraction = StrEnum("ContactInteraction", [(i, i) for i in CONTACT_INTERACTIONS],
                             module=__name__)
#: How the main condition is chosen: ``reach`` derives it from the training demonstrations'
#: contact phases and Pepper's reach (:func:`hsmm_study.sim.reach.derive_main_placement`);
#: ``configured`` takes the natural height (offset 0) at ``distance``.
MainPlacement = StrEnum("MainPlacement", [("reach", "reach"), ("configured", "configured")],
                        module=__name__)
#: The human models (hsmm_study.sim.trial.HumanModel): ``responsive`` moves the replayed hand
#: towards Pepper's in the contact phase of a contact interaction, ``replay`` is open loop.
HUMAN_MODELS = ("responsive", "replay")
HumanKind = StrEnum("HumanKind", [(h, h) for h in HUMAN_MODELS], module=__name__)


def _at_least_control_rate(value, node, prefix):
    control, high = node.get("control_rate_hz"), _PHYSICS_RANGE.high
    if isinstance(control, int | float) and value < control:
        return (f"must be >= {prefix}control_rate_hz ({control:g} Hz) and <= {high:g} Hz, "
                f"found {value!r}")
    return None


def _collar_in_range(offsets, node, prefix):
    collar, (low, high) = node.get("collar_height"), COLLAR_RANGE
    for i, offset in enumerate(offsets):
        if not low <= collar + offset <= high:
            return (f"[{i}] must keep collar_height + offset in [{low:g}, {high:g}] m, i.e. "
                    f"the offset in [{low - collar:g}, {high - collar:g}] m, found {offset!r}")
    return None


def _not_both_zero(value, node, prefix):
    if value == 0 and node.get("ik_damping") == 0:
        return f"and {prefix}ik_damping must not both be 0"
    return None


def _below_nyquist(value, node, prefix):
    nyquist = node.get("physics_rate_hz", 0) / 2
    if not 0.0 < value < nyquist:
        return (f"must be in (0, {nyquist:g}) Hz (below the Nyquist frequency of "
                f"physics_rate_hz), found {value!r}")
    return None


def _existing_file(value, node, prefix):
    if not Path(value).is_file():
        return (f": the robot model file {value} does not exist (null: the packaged "
                "pepper.urdf; a relative path is relative to the working directory)")
    return None


def _non_empty(value, node, prefix):
    return None if value else f"must name a link of the robot model, found {value!r}"


_DISTANCE = Range(0.3, 3.0, unit="m", note=" (the human's collar in front of Pepper's torso)")
_PHYSICS_RANGE = Range(60.0, 10000.0, unit="Hz")


@dataclass
class PepperTrialsConfig:
    """The ``sim`` config group (stored as ``schema/sim/pepper_trials``)."""

    controllers: list[Controller] = rule(default_factory=lambda: list(Controller), min_items=1,
                                         unique=True, what="controller")
    control_rate_hz: float = rule(100.0, range=Range(10.0, 1000.0, unit="Hz",
                                                     note=" (and at most physics_rate_hz)"))
    physics_rate_hz: float = rule(240.0, range=_PHYSICS_RANGE, check=_at_least_control_rate)
    # where the human's body frame sits (see hsmm_study.sim.scene.HumanPlacement), metres;
    # the main condition: derived from reach (main_placement=reach, added to the sweep) or
    # the natural height (offset 0) at distance (main_placement=configured)
    main_placement: MainPlacement = MainPlacement.reach
    # reachable: Pepper's palm centre can come this close to the human's (m)
    reach_tolerance: float = rule(0.02, range=Range(0.001, 0.2, unit="m"))
    distance: float = rule(0.85, range=_DISTANCE)
    lateral: float = rule(-0.08, range=Range(-1.0, 1.0, unit="m"))
    collar_height: float = rule(1.45, range=Range(*COLLAR_RANGE, unit="m",
                                                  note=" (above the floor)"))
    # the human's palm centre (the hand point of the metrics) beyond the wrist
    palm_offset: float = rule(0.05, range=Range(0.0, 0.2, unit="m"))
    # the placement sweep: every height offset x every distance (null: [distance])
    height_offsets: list[float] = rule(default_factory=lambda: [0.0, -0.55], min_items=1,
                                       unique=True, what="offset", check=_collar_in_range)
    distances: list[float] | None = rule(None, range=_DISTANCE, min_items=1, unique=True,
                                         what="distance")
    # null: the whole demonstration
    max_seconds: float | None = rule(None, above=0, unit="s")
    interactions: list[SimInteraction] | None = rule(None, min_items=1, unique=True,
                                                     what="interaction")
    max_test_demos: int | None = rule(None, at_least=1)
    # HSMM controller: first-order low-pass time constant of the command (s); 0: none
    smoothing_s: float = rule(0.0, range=Range(0.0, 5.0, unit="s"))
    # HSMM+IK: automatic contact states (within contact_margin m of the closest approach),
    # only for these interactions; contact_states overrides them per interaction
    contact_interactions: list[ContactInteraction] = rule(
        default_factory=lambda: list(ContactInteraction), unique=True, what="interaction")
    contact_margin: float = rule(0.1, range=Range(0.0, 1.0, unit="m"))
    contact_states: dict[SimInteraction, list[int]] = rule(default_factory=dict, at_least=0)
    ik_damping: float = rule(0.02, range=Range(0.0, 1.0, unit="rad"))
    ik_posture_weight: float = rule(1e-4, range=Range(0.0, 1.0, unit="m^2/rad^2"),
                                    check=_not_both_zero)
    ik_n_iter: int = rule(20, range=Range(1, 1000, unit="steps"))
    # the IK aims this far short of the human's palm centre, towards Pepper's (m): the two
    # hands' collision spheres (0.035 + 0.04 m) then overlap by 5 mm; 0: at the palm centre
    ik_standoff: float = rule(0.07, range=Range(0.0, 0.3, unit="m"))
    # IK only while the filter's probability of the contact states is at least this
    ik_min_contact_weight: float = fraction(0.05)
    # hard_coded: start when the human's hand moved this far (m); null: at t = 0
    start_displacement: float | None = rule(0.05, range=Range(0.0, 1.0, unit="m",
                                                              note=" or null"))
    hard_coded_reach_s: float = rule(1.0, range=Range(0.01, 10.0, unit="s"))
    # metrics
    contact_distance: float = rule(0.1, range=Range(0.001, 1.0, unit="m"))
    extension_fraction: float = fraction(0.8)
    # low-pass cut-off (Hz) of the executed hand path before its jerk measure
    jerk_cutoff_hz: float = rule(10.0, check=_below_nyquist)
    # another Pepper model (e.g. qibullet's; null: the packaged primitive one) and its link
    # at the palm centre (docs/simulation.md)
    urdf: str | None = rule(None, check=_existing_file)
    hand_link: str = rule("r_palm", check=_non_empty)
    # the human (docs/simulation.md, "The human"): responsive (in the contact phase of the
    # contact interactions the hand moves towards a meeting point human_gain of the way to
    # Pepper's palm, reacting human_delay_s late, by a minimum-jerk ramp of human_ramp_s,
    # at most human_max_correction m) or replay (open loop, the ablation)
    human: HumanKind = HumanKind.responsive
    human_gain: float = rule(0.5, range=Range(0.0, 1.0, note=" (fraction of the way to "
                                                               "Pepper's palm)"))
    human_delay_s: float = rule(0.2, range=Range(0.0, 2.0, unit="s"))
    human_ramp_s: float = rule(0.3, range=Range(0.01, 5.0, unit="s"))
    human_max_correction: float = rule(0.15, range=Range(0.0, 0.5, unit="m"))
    # sensing the human: the controller sees the tracker frame this many recorded frames
    # late (1: the previous frame), with Gaussian noise of this sigma (m) per axis on every
    # tracked joint (0: none), seeded by noise_seed and the demonstration
    tracking_latency_frames: int = rule(1, range=Range(0, 30, unit="frames"))
    tracking_noise_m: float = rule(0.0, range=Range(0.0, 0.1, unit="m"))
    noise_seed: int = rule(0, at_least=0)
    # figures: one trial (null: the first handshake test demo, else the first test demo)
    figures: bool = True
    figure_demo: str | None = None
    n_frames_in_strip: int = rule(5, range=Range(1, 50, unit="frames"))
    image_width: int = rule(320, range=Range(8, 4096, unit="px"))
    image_height: int = rule(240, range=Range(8, 4096, unit="px"))


CONFIG_SCHEMA = PepperTrialsConfig


def placements(sim: PepperTrialsConfig, main: tuple[float, float] | None = None
               ) -> list[tuple[float, float]]:
    """The (height_offset, distance) pairs of the sweep, the main condition first: every
    ``height_offsets`` entry x every ``distances`` entry, with ``main`` (a derived main
    condition) added to both lists when given, else :func:`main_placement`."""
    distances = [float(d) for d in (sim.distances if sim.distances is not None
                                    else [sim.distance])]
    heights = [float(h) for h in sim.height_offsets]
    if main is not None:
        main = (float(main[0]), float(main[1]))
        heights += [] if main[0] in heights else [main[0]]
        distances += [] if main[1] in distances else [main[1]]
    pairs = [(h, d) for h in heights for d in distances]
    main = main if main is not None else main_placement(sim)
    return [main] + [p for p in pairs if p != main] if main in pairs else pairs


def main_placement(sim: PepperTrialsConfig) -> tuple[float, float]:
    """The configured main condition: the natural height (offset 0, else the first listed
    offset) at ``distance`` (else the first listed distance)."""
    heights = [float(h) for h in sim.height_offsets]
    distances = [float(d) for d in (sim.distances or [sim.distance])]
    height = 0.0 if 0.0 in heights else heights[0]
    distance = float(sim.distance) if float(sim.distance) in distances else distances[0]
    return height, distance
