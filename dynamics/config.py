"""Configurations: the robot, its gait and the body wrench, from a TOML preset or file.

``load_config("paper")`` reads ``dynamics/presets/paper.toml``; ``load_config("my.toml")``
reads a user's file, which may name a preset to start from (``base = "paper"``) and give
only the keys it changes. Every key is known (see :data:`SCHEMA`): an unknown key, a
missing key, a wrong type or a bad value is a :class:`~footforce.errors.ConfigError`
naming it. Values are SI; ``*_deg`` keys are degrees.

A robot (:class:`~dynamics.robot.Robot`, one type) is described either by the paper's DH
link tables (:data:`DH_KEYS`, built by :func:`~dynamics.dh_model.dh_robot`) or by a URDF read
by Pinocchio (:data:`URDF_KEYS`: ``robot.urdf`` and ``robot.feet``, built by
:func:`~dynamics.urdf.urdf_robot`); a config gives the keys of one description only.
:data:`OPTIONAL` keys have defaults. A URDF robot's ``[gait]`` keys are optional too: those
left out are derived from its model (:mod:`footforce.dynamics.derive`), and ``[plan]`` says
how its trunk is planned (:mod:`footforce.dynamics.centroidal`; docs/planning.md).
"""

from __future__ import annotations

import math
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from footforce.dynamics import derive
from footforce.dynamics.centroidal import PLAN_METHODS, PlanSettings
from footforce.dynamics.dh_model import dh_robot
from footforce.dynamics.kinematics import KNEE_BRANCHES
from footforce.dynamics.leg import STANDARD_GRAVITY, LegModel
from footforce.dynamics.motors import (DEFAULT_GEAR_RATIO, DEFAULT_TORQUE_CONSTANT, DEFAULT_WINDING_RESISTANCE,
                                       MotorDataWarning, Motors)
from footforce.dynamics.robot import LEG_NAMES, Robot
from footforce.dynamics.urdf import resolve_urdf, urdf_robot
from footforce.errors import ConfigError, ModelError

PRESETS_DIR = Path(__file__).with_name("presets")
#: the most samples one gait cycle may have (cycle_time / dt): walk() peaks at about 8.4 kB
#: per sample (0.85 GB here, measured on the paper robot), so a config beyond it -- dt =
#: 1e-9 s, a cycle of 1e300 s -- is a ConfigError, not a MemoryError deep in numpy
MAX_SAMPLES = 100_000
MOUNTINGS = ("lateral",)
#: the keys a LegModel is built from
LEG_KEYS = frozenset({"robot.link_lengths", "robot.link_twists_deg", "robot.link_offsets", "robot.link_masses",
                      "robot.link_coms", "robot.link_inertias", "robot.inertia_about"})

WRENCH_MODELS = ("static", "floating-base")

# section -> key -> (kind, shape or choices); kinds: "number", "limit" (a number or +inf),
# "array", "choice", "string", "names"
SCHEMA: dict[str, dict[str, tuple[str, Any]]] = {
    "robot": {
        "urdf": ("string", None),
        "feet": ("names", 4),
        "gear_ratios": ("array", (3,)),
        "torque_constants": ("array", (3,)),
        "winding_resistances": ("array", (3,)),
        "link_lengths": ("array", (3,)),
        "link_twists_deg": ("array", (3,)),
        "link_offsets": ("array", (3,)),
        "link_masses": ("array", (3,)),
        "link_coms": ("array", (3, 3)),
        "link_inertias": ("array", (3, 6)),
        "inertia_about": ("choice", ("frame-origin", "com")),
        "trunk_mass": ("number", None),
        "hip_spacing": ("array", (2,)),
        "mounting": ("choice", MOUNTINGS),
        "knee": ("choice", KNEE_BRANCHES),
    },
    "gait": {
        "duty_factor": ("number", None),
        "cycle_time": ("number", None),
        "liftoff_phases": ("array", (4,)),
        "body_height": ("number", None),
        "body_speed": ("number", None),
        "foot_lateral_offset": ("number", None),
        "stroke_offset": ("number", None),
        "step_height": ("number", None),
        "swing_end_rates": ("choice", ("zero", "match")),
        "dt": ("number", None),
    },
    "wrench": {
        "weight": ("choice", ("total", "trunk")),
        "moment_about": ("choice", ("origin", "cog")),
        "gravity": ("number", None),
        "model": ("choice", WRENCH_MODELS),
    },
    "plan": {
        "method": ("choice", PLAN_METHODS),
        "mu": ("number", None),
        "fz_min": ("number", None),
        "fz_max": ("limit", None),
        "position_weight": ("number", None),
        "orientation_weight": ("number", None),
        "acceleration_weight": ("number", None),
        "angular_acceleration_weight": ("number", None),
        "solver": ("string", None),
        "max_samples": ("number", None),
    },
}
#: the keys of a robot from a URDF, and of the paper's kind (DH rows); a config has one set
URDF_KEYS = frozenset({"robot.urdf", "robot.feet"})
DH_KEYS = LEG_KEYS | {"robot.trunk_mass", "robot.hip_spacing", "robot.mounting", "robot.knee"}
MOTOR_KEYS = ("robot.gear_ratios", "robot.torque_constants", "robot.winding_resistances")
#: keys that may be left out, with their defaults (wrench.model: "static" for a DH robot,
#: "floating-base" for a URDF one; plan.method: "centroidal" for a URDF robot with the
#: floating-base wrench, else "level"; plan.fz_min: :data:`FZ_MIN_SHARE` of the robot's weight)
OPTIONAL: dict[str, Any] = {
    "robot.gear_ratios": [DEFAULT_GEAR_RATIO] * 3,
    "robot.torque_constants": [DEFAULT_TORQUE_CONSTANT] * 3,
    "robot.winding_resistances": [DEFAULT_WINDING_RESISTANCE] * 3,
    "wrench.model": None,
    "wrench.weight": "total",
    "wrench.moment_about": "origin",
    "wrench.gravity": STANDARD_GRAVITY,
    "plan.method": None,
    "plan.fz_min": None,
    **{f"plan.{key}": getattr(PlanSettings(), key) for key in ("mu", "fz_max", "position_weight", "orientation_weight",
                                                              "acceleration_weight", "angular_acceleration_weight",
                                                              "solver", "max_samples")},
}
#: the plan's least vertical force per stance foot by default, a share of the robot's weight
FZ_MIN_SHARE = 0.02


def _check_value(where: str, value: Any, kind: str, spec: Any) -> Any:
    if kind == "string":
        if not isinstance(value, str) or not value:
            raise ConfigError(f"{where} must be a non-empty string, got {value!r}")
        return value
    if kind == "names":
        if not isinstance(value, list) or len(value) != spec or not all(isinstance(x, str) and x for x in value):
            raise ConfigError(f"{where} must be a list of {spec} names, got {value!r}")
        return tuple(value)
    if kind in ("number", "limit"):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where} must be a number, got {value!r} ({type(value).__name__})")
        if not (math.isfinite(value) or (kind == "limit" and value == math.inf)):
            raise ConfigError(f"{where} must be finite, got {value!r}")
        return float(value)
    if kind == "choice":
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string, one of {list(spec)}, got {value!r} ({type(value).__name__})")
        if value not in spec:
            raise ConfigError(f"{where} = {value!r} is not one of {list(spec)}")
        return value
    flat = np.array(value, dtype=object).ravel() if isinstance(value, list) else None
    if flat is None or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in flat):
        raise ConfigError(f"{where} must be an array of numbers of shape {spec}, got {value!r}")
    array = np.array(value, dtype=float)
    if array.shape != spec:
        raise ConfigError(f"{where} must have shape {spec}, got {array.shape}: {value!r}")
    if not np.all(np.isfinite(array)):
        raise ConfigError(f"{where} must be finite, got {value!r}")
    return array


def _positive(where: str, value: float, *, allow_zero: bool = False) -> None:
    if value < 0 or (value == 0 and not allow_zero):
        raise ConfigError(f"{where} must be {'>=' if allow_zero else '>'} 0, got {value}")


@dataclass(frozen=True)
class Gait:
    """A periodic gait: each leg lifts off at ``liftoff_phases[i] * cycle_time`` and swings
    for ``(1 - duty_factor) * cycle_time``; see docs/conventions.md ("Gait schedule").
    ``dt`` divides ``cycle_time`` into at most :data:`MAX_SAMPLES` samples."""

    duty_factor: float
    cycle_time: float  # T [s]
    liftoff_phases: np.ndarray  # (4,), fraction of T, LF RF LH RH
    body_height: float  # h [m]
    body_speed: float  # v [m/s]
    foot_lateral_offset: float  # R0 [m]
    stroke_offset: float  # x_off [m]
    step_height: float  # hs [m]
    swing_end_rates: str  # "zero" | "match"
    dt: float  # [s]

    def __post_init__(self):
        if not 0.0 < self.duty_factor <= 1.0:
            raise ConfigError(f"gait.duty_factor must lie in (0, 1], got {self.duty_factor}")
        phases = np.asarray(self.liftoff_phases, dtype=float)
        if phases.shape != (4,):
            raise ConfigError(f"gait.liftoff_phases needs one phase per leg (4), got {len(np.atleast_1d(phases))}: {phases.tolist()}")
        if np.any((phases < 0.0) | (phases >= 1.0)):
            raise ConfigError(f"gait.liftoff_phases must lie in [0, 1), got {phases.tolist()}")
        _positive("gait.cycle_time", self.cycle_time)
        _positive("gait.dt", self.dt)
        _positive("gait.body_height", self.body_height)
        _positive("gait.body_speed", self.body_speed, allow_zero=True)
        _positive("gait.step_height", self.step_height, allow_zero=True)
        _positive("gait.foot_lateral_offset", self.foot_lateral_offset)
        n = self.cycle_time / self.dt
        if not n <= MAX_SAMPLES:
            raise ConfigError(
                f"gait.cycle_time = {self.cycle_time} s at gait.dt = {self.dt} s is {n:.4g} samples "
                f"per cycle, beyond the budget of MAX_SAMPLES = {MAX_SAMPLES} (walk() needs about "
                f"8.4 kB per sample): raise gait.dt or shorten gait.cycle_time"
            )
        if abs(n - round(n)) > 1e-6 * max(n, 1.0) or round(n) < 1:
            raise ConfigError(
                f"gait.dt = {self.dt} s does not divide gait.cycle_time = {self.cycle_time} s "
                f"(T/dt = {n:.6g} is not an integer)"
            )

    @property
    def n_samples(self) -> int:
        """Samples per cycle, N = T/dt."""
        return int(round(self.cycle_time / self.dt))

    @property
    def stroke(self) -> float:
        """S = β v T [m]."""
        return self.duty_factor * self.body_speed * self.cycle_time

    @property
    def swing_time(self) -> float:
        """Ts = (1 - β) T [s]."""
        return (1.0 - self.duty_factor) * self.cycle_time


@dataclass(frozen=True)
class WrenchSpec:
    """What the body wrench W holds. ``model = "static"``: the weight only, ``weight``
    "total" (trunk + legs) or "trunk", moments about the body ``"origin"`` or the
    instantaneous centre of gravity ``"cog"``. ``"floating-base"``: the trunk rows of the
    whole robot's inverse dynamics (docs/conventions.md, "Real robots")."""

    weight: str = "total"
    moment_about: str = "origin"
    gravity: float = STANDARD_GRAVITY  # [m/s^2]
    model: str = "static"


@dataclass(frozen=True, eq=False)
class Config:
    """A whole scenario: robot, gait, wrench; ``values`` keeps the flat ``section.key``
    table it was built from (for reports and :meth:`with_overrides`)."""

    name: str
    robot: Robot
    gait: Gait
    wrench: WrenchSpec
    values: Mapping[str, Any] = field(repr=False)
    #: how the trunk is planned (``[plan]``)
    plan: PlanSettings = field(default_factory=lambda: PlanSettings(method="level"))
    #: the keys of ``values`` derived from the robot's model (not given), and the named gait
    #: they were derived for
    derived: frozenset = frozenset()
    gait_name: str = derive.DEFAULT_GAIT

    def with_overrides(self, overrides: Mapping[str, Any], name: str | None = None) -> "Config":
        """A new config with ``{"section.key": value}`` replaced (validated like a file)."""
        robot_changed = any(key.startswith("robot.") for key in overrides)
        kept = {k: v for k, v in self.values.items() if k not in self.derived}  # derived again from the new values
        tree = {section: dict(keys) for section, keys in _tree(kept).items()}
        for dotted, value in overrides.items():
            section, _, key = dotted.partition(".")
            if section not in SCHEMA or key not in SCHEMA[section]:
                raise ConfigError(f"unknown config key {dotted!r}; known keys: {sorted(known_keys())}")
            tree[section][key] = value.tolist() if isinstance(value, np.ndarray) else value
        name = name or f"{self.name}+overrides"
        same_robot = not robot_changed
        if "robot.urdf" in self.values:
            return build_config(tree, name, robot=self.robot if same_robot else None, gait_name=self.gait_name)
        same_leg = not any(key in LEG_KEYS for key in overrides)  # keep the built (and reported) leg
        leg = self.robot.leg
        return build_config(tree, name, leg=leg if same_leg else None, warn_unphysical=leg.warn_unphysical,
                            robot=self.robot if same_robot else None)

    def __str__(self) -> str:
        g = self.gait
        return (
            f"Config {self.name!r}: {self.robot.total_mass:.3f} kg robot (trunk {self.robot.trunk_mass} kg), "
            f"beta={g.duty_factor}, T={g.cycle_time} s, v={g.body_speed} m/s, h={g.body_height} m, dt={g.dt} s"
        )


def known_keys() -> list[str]:
    """Every ``section.key`` a config may set."""
    return [f"{s}.{k}" for s, keys in SCHEMA.items() for k in keys]


def _tree(flat: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    tree: dict[str, dict[str, Any]] = {s: {} for s in SCHEMA}
    for dotted, value in flat.items():
        section, _, key = dotted.partition(".")
        tree[section][key] = value
    return tree


def _check_tree(tree: Mapping[str, Any], name: str) -> dict[str, Any]:
    """The flat, validated ``section.key`` values of a complete tree, defaults filled in."""
    for section in tree:
        if section not in SCHEMA:
            raise ConfigError(f"unknown section [{section}] in config {name!r}; known: {list(SCHEMA)}")
    robot_keys = tree.get("robot", {})
    urdf = isinstance(robot_keys, Mapping) and ("urdf" in robot_keys or "feet" in robot_keys)
    own, other = (URDF_KEYS, DH_KEYS) if urdf else (DH_KEYS, URDF_KEYS)
    v: dict[str, Any] = {}
    for section, keys in SCHEMA.items():
        given = tree.get(section, {})
        if not isinstance(given, Mapping):
            raise ConfigError(f"[{section}] in config {name!r} must be a table, got {given!r}")
        for key in given:
            if key not in keys:
                raise ConfigError(f"unknown key {section}.{key} in config {name!r}; known keys of [{section}]: {sorted(keys)}")
            if f"{section}.{key}" in other:
                kind = "robot.urdf/robot.feet (a URDF robot)" if urdf else "the DH link tables (no robot.urdf)"
                raise ConfigError(f"{section}.{key} does not go with {kind} in config {name!r}; "
                                  f"a config describes its robot by one of the two (start a URDF robot from a URDF preset)")
        for key, (kind, spec) in keys.items():
            dotted = f"{section}.{key}"
            if dotted in other:
                continue
            if key in given:
                v[dotted] = _check_value(dotted, given[key], kind, spec)
            elif dotted in OPTIONAL:
                default = OPTIONAL[dotted]
                if dotted == "wrench.model":
                    default = "floating-base" if urdf else "static"
                if dotted == "plan.method":
                    default = "centroidal" if urdf and v.get("wrench.model") == "floating-base" else "level"
                if default is not None:  # plan.fz_min: from the robot's weight (build_config)
                    v[dotted] = _check_value(dotted, default, kind, spec)
            elif not (urdf and section == "gait"):  # a URDF robot's gait keys are derived (build_config)
                raise ConfigError(f"missing key {dotted} in config {name!r}")
    _positive("wrench.gravity", v["wrench.gravity"], allow_zero=True)
    if v["plan.method"] == "centroidal" and v["wrench.model"] != "floating-base":
        raise ConfigError(f"plan.method = 'centroidal' in config {name!r} needs wrench.model = 'floating-base' (the "
                          f"wrench of the planned motion); the static wrench goes with plan.method = 'level'")
    if v["wrench.model"] == "floating-base":
        for key, plain in (("wrench.weight", "total"), ("wrench.moment_about", "origin")):
            if v[key] != plain:
                raise ConfigError(f"{key} = {v[key]!r} applies to wrench.model = 'static' only; "
                                  f"the floating-base wrench is the whole robot's, about the body origin ({plain!r})")
    return v


def _motors(v: Mapping[str, Any]) -> Motors:
    return Motors(v["robot.gear_ratios"], v["robot.torque_constants"], v["robot.winding_resistances"])


def _build_urdf_robot(v: Mapping[str, Any], name: str) -> Robot:
    try:
        return urdf_robot(resolve_urdf(v["robot.urdf"]), v["robot.feet"], _motors(v))
    except ConfigError as exc:
        raise ConfigError(f"config {name!r}: {exc}") from exc


def _plan(v: Mapping[str, Any]) -> PlanSettings:
    keys = {k.split(".", 1)[1]: val for k, val in v.items() if k.startswith("plan.")}
    try:
        return PlanSettings(**keys)
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc


def _derive_gait(v: dict[str, Any], robot: Robot, gait_name: str) -> set[str]:
    """Fill the gait keys and plan.fz_min ``v`` lacks from ``robot``'s model; the keys filled."""
    filled = set()
    for key, value in derive.derived_gait(robot, gait_name, v["wrench.gravity"]).items():
        dotted = f"gait.{key}"
        if dotted not in v:
            v[dotted] = _check_value(dotted, value, *SCHEMA["gait"][key])
            filled.add(dotted)
    if "plan.fz_min" not in v:
        v["plan.fz_min"] = FZ_MIN_SHARE * robot.total_mass * v["wrench.gravity"]
        filled.add("plan.fz_min")
    return filled


def build_config(tree: Mapping[str, Any], name: str, leg: LegModel | None = None, *,
                 warn_unphysical: bool = True, robot: Robot | None = None,
                 gait_name: str = derive.DEFAULT_GAIT) -> Config:
    """Validate a ``{section: {key: value}}`` tree and build the :class:`Config` (``leg``:
    an already built DH leg for unchanged ``robot.link_*`` values; else a new one, built with
    ``warn_unphysical``, see :class:`~dynamics.leg.LegModel`; ``robot``: an already built
    robot for unchanged ``robot.*`` values). A URDF robot's missing gait keys come from its
    model for the named gait ``gait_name`` (:func:`dynamics.derive.derived_gait`);
    :attr:`Config.derived` names the keys filled from the robot or the other keys."""
    v = _check_tree(tree, name)
    plan = tree.get("plan", {})
    derived = frozenset() if isinstance(plan, Mapping) and "method" in plan else frozenset({"plan.method"})
    if "robot.urdf" in v:
        built, robot = robot is None, robot or _build_urdf_robot(v, name)
        if built and not any(key.split(".")[1] in tree.get("robot", {}) for key in MOTOR_KEYS):
            warnings.warn(MotorDataWarning(
                f"config {name!r}: robot.urdf = {tree['robot']['urdf']!r} comes with no motor data (robot.gear_ratios, "
                f"robot.torque_constants, robot.winding_resistances): Joule losses use the defaults G = "
                f"{DEFAULT_GEAR_RATIO:g}, k_t = {DEFAULT_TORQUE_CONSTANT:g} N m/A, R = {DEFAULT_WINDING_RESISTANCE:g} ohm "
                f"(dynamics/motors.py)"), stacklevel=3)
        derived |= _derive_gait(v, robot, gait_name)
    gait = Gait(**{k.split(".", 1)[1]: val for k, val in v.items() if k.startswith("gait.")})
    wrench = WrenchSpec(v["wrench.weight"], v["wrench.moment_about"], v["wrench.gravity"], v["wrench.model"])
    values = {k: (val.tolist() if isinstance(val, np.ndarray) else list(val) if isinstance(val, tuple) else val)
              for k, val in v.items()}
    if "robot.urdf" in v:
        return Config(name, robot, gait, wrench, values, _plan(v), frozenset(derived), gait_name)
    _positive("robot.trunk_mass", v["robot.trunk_mass"], allow_zero=True)
    if leg is None:
        try:
            leg = LegModel.from_table(
                v["robot.link_lengths"],
                np.radians(v["robot.link_twists_deg"]),
                v["robot.link_offsets"],
                v["robot.link_masses"],
                v["robot.link_coms"],
                v["robot.link_inertias"],
                inertia_about=v["robot.inertia_about"],
                warn_unphysical=warn_unphysical,
            )
        except ModelError as exc:
            raise ConfigError(f"config {name!r}: robot.{exc}") from exc
    if robot is None:
        robot = dh_robot(leg, v["robot.trunk_mass"], v["robot.hip_spacing"], v["robot.mounting"], v["robot.knee"],
                         _motors(v))
    return Config(name, robot, gait, wrench, values, _plan(v), frozenset(derived))


def available_presets() -> list[str]:
    """Names of the built-in presets."""
    return sorted(p.stem for p in PRESETS_DIR.glob("*.toml"))


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from exc
    except OSError as exc:
        raise ConfigError(f"cannot read config file {path}: {exc.strerror}") from exc


def _resolve(name_or_path: str | Path, seen: tuple[str, ...] = ()) -> tuple[dict[str, Any], str]:
    text = str(name_or_path)
    path = Path(text)
    from_file = text.endswith(".toml") or path.is_file()  # a directory named like a preset is not a config
    if from_file:
        tree, name = _read_toml(path), path.stem
    elif text in available_presets():
        tree, name = _read_toml(PRESETS_DIR / f"{text}.toml"), text
    else:
        raise ConfigError(f"unknown preset {text!r} (and no such file); presets: {available_presets()}")
    urdf = tree.get("robot", {}).get("urdf") if isinstance(tree.get("robot"), Mapping) else None
    if from_file and isinstance(urdf, str) and urdf.endswith(".urdf") and not Path(urdf).expanduser().is_absolute():
        tree["robot"]["urdf"] = str(path.parent / urdf)  # a relative URDF is found beside this file
    base = tree.pop("base", None)
    if base is None:
        return tree, name
    if not isinstance(base, str):
        raise ConfigError(f"base in {text!r} must be a preset name or path, got {base!r}")
    if base in seen:
        raise ConfigError(f"config {text!r} has a circular base chain: {' -> '.join(seen + (base,))}")
    if from_file and base.endswith(".toml") and not Path(base).is_absolute():
        base = str(path.parent / base)  # a relative base file is found beside this file
    merged, _ = _resolve(base, seen + (text,))
    child_urdf = tree.get("robot", {}).get("urdf") if isinstance(tree.get("robot"), Mapping) else None
    if child_urdf is not None and child_urdf != merged.get("robot", {}).get("urdf"):
        # another robot: what the base file says carries over (its gait keys, wrench, plan,
        # foot names), but not its robot's motors or links; the keys no file gives are
        # derived from the new robot's model
        robot = merged.get("robot", {})
        for dotted in MOTOR_KEYS + tuple(DH_KEYS):
            robot.pop(dotted.split(".", 1)[1], None)
    for section, keys in tree.items():
        if not isinstance(keys, Mapping):
            raise ConfigError(f"[{section}] in config {text!r} must be a table, got {keys!r}")
        merged.setdefault(section, {}).update(keys)
    return merged, name


def _is_urdf(tree: Mapping[str, Any]) -> bool:
    robot = tree.get("robot", {})
    return isinstance(robot, Mapping) and "urdf" in robot


def gait_names(name_or_path: str | Path) -> list[str]:
    """The named gaits a preset or file offers, for ``gait=``: its ``[gaits.NAME]`` tables
    and, for a URDF robot, every gait :data:`dynamics.derive.GAITS` derives."""
    tree = _resolve(name_or_path)[0]
    gaits = tree.get("gaits", {})
    names = set(gaits) if isinstance(gaits, Mapping) else set()
    return sorted(names | (set(derive.GAITS) if _is_urdf(tree) else set()))


def load_config(name_or_path: str | Path = "paper", overrides: Mapping[str, Any] | None = None, *,
                warn_unphysical: bool = True, gait: str | None = None) -> Config:
    """Read a preset by name (``"paper"``) or a TOML file; optional ``{"section.key": value}``
    overrides on top. Raises :class:`~footforce.errors.ConfigError` naming any bad key.

    ``gait``: one of the file's named gaits, a ``[gaits.NAME]`` table of ``[gait]`` keys put
    over its ``[gait]``; for a URDF robot also any gait of :data:`dynamics.derive.GAITS`
    (``stand``, ``wave``, ``trot``, ``pace``, ``bound``), whose keys the file's ``[gait]`` and
    ``[gaits.NAME]`` do not give are derived from the model; the config is named
    ``NAME/GAIT`` then. None: the ``[gait]`` table as it is; for a URDF robot its default
    gait, :data:`dynamics.derive.DEFAULT_GAIT` (the wave walk: ``[gaits.wave]`` over
    ``[gait]``, the rest derived), the config keeping its name.

    ``warn_unphysical``: emit a :class:`~dynamics.leg.PhysicalConsistencyWarning` for a
    link inertia no rigid body can have (the paper's link 3); False for callers that
    report it otherwise. :meth:`Config.with_overrides` keeps the choice for a rebuilt leg.
    """
    tree, name = _resolve(name_or_path)
    gaits = tree.pop("gaits", {})
    if not isinstance(gaits, Mapping) or not all(isinstance(g, Mapping) for g in gaits.values()):
        raise ConfigError(f"[gaits] in config {name!r} must hold tables of [gait] keys, got {gaits!r}")
    urdf = _is_urdf(tree)
    if gait is not None and gait not in gaits and not (urdf and gait in derive.GAITS):
        known = sorted(set(gaits) | (set(derive.GAITS) if urdf else set()))
        raise ConfigError(f"gait {gait!r} is not a gait of config {name!r}; its gaits: {known}")
    # no name: a URDF robot walks its default gait, the derived wave walk with its [gaits.wave]
    table = gait if gait is not None else (derive.DEFAULT_GAIT if urdf else None)
    for key in gaits.get(table, {}):
        if key not in SCHEMA["gait"]:
            raise ConfigError(f"unknown key gaits.{table}.{key} in config {name!r}; known keys of [gait]: "
                              f"{sorted(SCHEMA['gait'])}")
    tree.setdefault("gait", {}).update(gaits.get(table, {}))
    if gait is not None:
        name = f"{name}/{gait}"
    gait_name = gait if gait in derive.GAITS else derive.DEFAULT_GAIT
    config = build_config(tree, name, warn_unphysical=warn_unphysical, gait_name=gait_name)
    return config.with_overrides(overrides, name) if overrides else config
