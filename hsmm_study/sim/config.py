"""The ``sim`` config group of the ``pepper_trials`` experiment and its validation (no
pybullet import, so the CLI can register it cheaply)."""

import math
from dataclasses import dataclass, field
from pathlib import Path

CONTROLLERS = ("hard_coded", "hsmm", "hsmm_ik")
CONTACT_INTERACTIONS = ("handshake", "rocket_fist_bump", "parachute_fist_bump")
_INTERACTIONS = ("hand_wave", *CONTACT_INTERACTIONS)

#: Allowed ranges (inclusive) of the numeric sim keys, with their units.
RANGES = {
    "control_rate_hz": (10.0, 1000.0, "Hz"),
    "physics_rate_hz": (60.0, 10000.0, "Hz"),
    "distance": (0.3, 3.0, "m"),
    "lateral": (-1.0, 1.0, "m"),
    "collar_height": (0.5, 2.2, "m"),
    "palm_offset": (0.0, 0.2, "m"),
    "smoothing_s": (0.0, 5.0, "s"),
    "contact_margin": (0.0, 1.0, "m"),
    "ik_damping": (0.0, 1.0, "rad"),
    "ik_posture_weight": (0.0, 1.0, "m^2/rad^2"),
    "ik_n_iter": (1, 1000, "steps"),
    "ik_standoff": (0.0, 0.3, "m"),
    "baseline_reach_s": (0.01, 10.0, "s"),
    "contact_distance": (0.001, 1.0, "m"),
    "n_frames_in_strip": (1, 50, "frames"),
    "image_width": (8, 4096, "px"),
    "image_height": (8, 4096, "px"),
}
#: Where the human's collar may be (m above the floor) after its height offset.
COLLAR_RANGE = (0.5, 2.2)


@dataclass
class PepperTrialsConfig:
    """The ``sim`` config group (registered as ``sim/pepper_trials_schema``)."""

    controllers: list[str] = field(default_factory=lambda: list(CONTROLLERS))
    control_rate_hz: float = 100.0
    physics_rate_hz: float = 240.0
    # where the human's body frame sits (see hsmm_study.sim.scene.HumanPlacement), metres;
    # distance and height offset 0 (the natural height) are the main condition
    distance: float = 0.85
    lateral: float = -0.08
    collar_height: float = 1.45
    # the human's palm centre (the hand point of the metrics) beyond the wrist
    palm_offset: float = 0.05
    # the placement sweep: every height offset x every distance (null: [distance])
    height_offsets: list[float] = field(default_factory=lambda: [0.0, -0.55])
    distances: list[float] | None = None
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
    # the IK aims this far short of the human's palm centre, towards Pepper's (m): the two
    # hands' collision spheres (0.035 + 0.04 m) then overlap by 5 mm; 0: at the palm centre
    ik_standoff: float = 0.07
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
    # another Pepper model (e.g. qibullet's; null: the packaged primitive one) and its link
    # at the palm centre (docs/simulation.md)
    urdf: str | None = None
    hand_link: str = "r_palm"
    # figures: one trial (null: the first handshake test demo, else the first test demo)
    figures: bool = True
    figure_demo: str | None = None
    n_frames_in_strip: int = 5
    image_width: int = 320
    image_height: int = 240


CONFIG_SCHEMA = PepperTrialsConfig


def _number(name: str, value, kind=float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"sim.{name} must be a number, found {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"sim.{name} must be finite, found {value!r}")
    if kind is int and int(value) != value:
        raise ValueError(f"sim.{name} must be a whole number, found {value!r}")
    return value


def _in_range(name: str, value, low, high, unit: str, why: str = "") -> None:
    _number(name, value)
    if not low <= value <= high:
        raise ValueError(
            f"sim.{name} must be in [{low:g}, {high:g}] {unit}{why}, found {value!r}"
        )


def _names(name: str, values, allowed, allow_empty: bool = False) -> None:
    if values is None:
        return
    values = list(values)
    if not values and not allow_empty:
        raise ValueError(f"sim.{name} must name at least one of {list(allowed)}, found []")
    unknown = [v for v in values if v not in allowed]
    if unknown:
        raise ValueError(f"sim.{name}: unknown {unknown}; allowed: {list(allowed)}")
    if len(set(values)) != len(values):
        raise ValueError(f"sim.{name} lists a name twice: {values}")


def validate(sim: PepperTrialsConfig) -> None:
    """``ValueError`` naming the first bad key of ``sim``, its allowed range and its value.

    Runs before any data is loaded or model fitted (the experiment's first step).
    """
    why = {
        "distance": " (the human's collar in front of Pepper's torso)",
        "control_rate_hz": " (and at most physics_rate_hz)",
        "collar_height": " (above the floor)",
    }
    for name, (low, high, unit) in RANGES.items():
        value = getattr(sim, name)
        _number(name, value, int if isinstance(low, int) else float)
        _in_range(name, value, low, high, unit, why.get(name, ""))
    if sim.control_rate_hz > sim.physics_rate_hz:
        raise ValueError(
            f"sim.physics_rate_hz must be >= sim.control_rate_hz ({sim.control_rate_hz:g} Hz) "
            f"and <= {RANGES['physics_rate_hz'][1]:g} Hz, found {sim.physics_rate_hz!r}"
        )
    _names("controllers", sim.controllers, CONTROLLERS)
    _names("interactions", sim.interactions, _INTERACTIONS)
    _names("contact_interactions", sim.contact_interactions, CONTACT_INTERACTIONS,
           allow_empty=True)
    if sim.height_offsets is None or len(sim.height_offsets) == 0:
        raise ValueError(
            "sim.height_offsets must list at least one height offset (m; 0: the natural "
            "height), found []"
        )
    for i, offset in enumerate(sim.height_offsets):
        _number(f"height_offsets[{i}]", offset)
        collar = sim.collar_height + offset
        if not COLLAR_RANGE[0] <= collar <= COLLAR_RANGE[1]:
            raise ValueError(
                f"sim.height_offsets[{i}] must keep collar_height + offset in "
                f"[{COLLAR_RANGE[0]:g}, {COLLAR_RANGE[1]:g}] m, i.e. the offset in "
                f"[{COLLAR_RANGE[0] - sim.collar_height:g}, "
                f"{COLLAR_RANGE[1] - sim.collar_height:g}] m, found {offset!r}"
            )
    if len(set(sim.height_offsets)) != len(sim.height_offsets):
        raise ValueError(f"sim.height_offsets lists an offset twice: {list(sim.height_offsets)}")
    if sim.distances is not None:
        if len(sim.distances) == 0:
            raise ValueError("sim.distances must list at least one distance (m) or be null, "
                             "found []")
        low, high, unit = RANGES["distance"]
        for i, distance in enumerate(sim.distances):
            _in_range(f"distances[{i}]", distance, low, high, unit, why["distance"])
        if len(set(sim.distances)) != len(sim.distances):
            raise ValueError(f"sim.distances lists a distance twice: {list(sim.distances)}")
    if sim.max_seconds is not None:
        _number("max_seconds", sim.max_seconds)
        if not sim.max_seconds > 0:
            raise ValueError(f"sim.max_seconds must be > 0 s or null, found {sim.max_seconds!r}")
    if sim.max_test_demos is not None:
        _number("max_test_demos", sim.max_test_demos, int)
        if sim.max_test_demos < 1:
            raise ValueError(
                f"sim.max_test_demos must be >= 1 or null (every test demo), found "
                f"{sim.max_test_demos!r}"
            )
    if sim.ik_damping == 0 and sim.ik_posture_weight == 0:
        raise ValueError("sim.ik_damping and sim.ik_posture_weight must not both be 0")
    _number("ik_min_contact_weight", sim.ik_min_contact_weight)
    if not 0.0 < sim.ik_min_contact_weight <= 1.0:
        raise ValueError(
            f"sim.ik_min_contact_weight must be in (0, 1], found {sim.ik_min_contact_weight!r}"
        )
    _number("extension_fraction", sim.extension_fraction)
    if not 0.0 < sim.extension_fraction <= 1.0:
        raise ValueError(
            f"sim.extension_fraction must be in (0, 1], found {sim.extension_fraction!r}"
        )
    _number("jerk_cutoff_hz", sim.jerk_cutoff_hz)
    if not 0.0 < sim.jerk_cutoff_hz < sim.physics_rate_hz / 2:
        raise ValueError(
            f"sim.jerk_cutoff_hz must be in (0, {sim.physics_rate_hz / 2:g}) Hz (below the "
            f"Nyquist frequency of physics_rate_hz), found {sim.jerk_cutoff_hz!r}"
        )
    if sim.start_displacement is not None:
        _in_range("start_displacement", sim.start_displacement, 0.0, 1.0, "m", " or null")
    for interaction, states in (sim.contact_states or {}).items():
        if interaction not in _INTERACTIONS:
            raise ValueError(
                f"sim.contact_states: unknown interaction {interaction!r}; allowed: "
                f"{list(_INTERACTIONS)}"
            )
        if any(isinstance(k, bool) or not isinstance(k, int) or k < 0 for k in states):
            raise ValueError(
                f"sim.contact_states.{interaction} must list state indices >= 0, found "
                f"{list(states)}"
            )
    if sim.urdf is not None and not Path(sim.urdf).is_file():
        raise ValueError(
            f"sim.urdf: the robot model file {sim.urdf} does not exist (null: the packaged "
            "pepper.urdf; a relative path is relative to the working directory)"
        )
    if not isinstance(sim.hand_link, str) or not sim.hand_link:
        raise ValueError(f"sim.hand_link must name a link of the robot model, found "
                         f"{sim.hand_link!r}")


def placements(sim: PepperTrialsConfig) -> list[tuple[float, float]]:
    """The (height_offset, distance) pairs of the sweep, the main condition (height offset
    0 when listed, at ``distance``) first."""
    distances = list(sim.distances) if sim.distances is not None else [sim.distance]
    heights = list(sim.height_offsets)
    pairs = [(float(h), float(d)) for h in heights for d in distances]
    main = main_placement(sim)
    return [main] + [p for p in pairs if p != main] if main in pairs else pairs


def main_placement(sim: PepperTrialsConfig) -> tuple[float, float]:
    """The main condition: the natural height (offset 0, else the first listed offset) at
    ``distance`` (else the first listed distance)."""
    heights = [float(h) for h in sim.height_offsets]
    distances = [float(d) for d in (sim.distances or [sim.distance])]
    height = 0.0 if 0.0 in heights else heights[0]
    distance = float(sim.distance) if float(sim.distance) in distances else distances[0]
    return height, distance
