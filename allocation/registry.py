"""Allocators by name or spec: ``get_allocator("qp-force:cone=cone")``,
``available_allocators()``, ``allocator_options(name)``, ``parse_spec(text)``,
``register_allocator(name, factory)`` for one's own, and ``controller_allocator(spec)``
with the settings recommended in a control loop (:data:`CONTROLLER_OPTIONS`).

A spec is one of

- ``NAME`` or ``NAME:KEY=VALUE,...``: a registered allocator (``qp-force:cone=cone``);
- ``MODULE:ATTRIBUTE`` or ``MODULE:ATTRIBUTE:KEY=VALUE,...``: the class or factory
  ``ATTRIBUTE`` of the importable module ``MODULE`` (a dotted path of Python identifiers,
  ``mylab.allocators:DampedLeastSquares:damping=0.01``), imported when the spec is used.

The two cannot be confused: the text after a registered name's ``:`` always holds a
``=``, the text after a module's ``:`` is an identifier.

Each factory takes exactly the options its allocator understands (by keyword), so an
unknown option is a TypeError naming it. The defaults live in the factories'
signatures, units and meanings in an ``OPTION_DOCS`` attribute (``{option: (unit,
description)}``; optional for one's own), nowhere else.
"""

from __future__ import annotations

import importlib
import inspect
import re
from dataclasses import dataclass
from functools import partial

from footforce.allocation.closed_form import ClosedFormAllocator
from footforce.allocation.protocol import Allocator
from footforce.errors import AllocatorNotFound, MissingDependency, ProblemError

#: what a registered name may hold: no ``:``, ``,``, ``=`` or space, which the specs use
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]*")
#: the methods every allocator has (:class:`~footforce.allocation.protocol.Allocator`)
_METHODS = ("allocate", "allocate_batch", "reset")


def _min_force() -> Allocator:
    return ClosedFormAllocator("force")


def _min_torque() -> Allocator:
    return ClosedFormAllocator("torque")


def _min_joule() -> Allocator:
    return ClosedFormAllocator("joule")


_FACTORIES = {  # name -> (factory, the class whose OPTION_DOCS describe its options)
    "min-force": (_min_force, ClosedFormAllocator),
    "min-torque": (_min_torque, ClosedFormAllocator),
    "min-power": (partial(ClosedFormAllocator, "power"), ClosedFormAllocator),
    "min-joule": (_min_joule, ClosedFormAllocator),
}
#: name -> (module, class, objective or None): built in, imported on first use (the QPs'
#: backends and HiGHS take a tenth of a second and more to import); a registered
#: allocator of the same name (``replace=True``) shadows the entry
_LAZY = {
    "qp-force": ("footforce.allocation.qp", "QPAllocator", "force"),
    "qp-torque": ("footforce.allocation.qp", "QPAllocator", "torque"),
    "qp-power": ("footforce.allocation.qp", "QPAllocator", "power"),
    "qp-joule": ("footforce.allocation.qp", "QPAllocator", "joule"),
    "min-abs-power": ("footforce.allocation.lp", "MinAbsPowerAllocator", None),
}


def register_allocator(name: str, factory, *, replace: bool = False) -> None:
    """Make ``factory`` the allocator ``name`` for :func:`get_allocator`,
    :func:`allocator_options` and every spec of this process (``NAME:KEY=VALUE,...``).

    ``factory``: a class or callable whose keyword parameters, each with a default, are
    the allocator's options (listed by :func:`allocator_options` from its signature; an
    ``OPTION_DOCS`` attribute ``{option: (unit, description)}`` documents them), and which
    returns an object with ``allocate``, ``allocate_batch`` and ``reset``
    (:class:`~footforce.allocation.Allocator`). ``name``: letters, digits and ``_ . + -``.

    The registry is this process's: Dask workers (``footforce sweep``) and other commands
    do not see it; there, give the allocator as ``MODULE:ATTRIBUTE``. Raises ValueError for
    a bad name or one already registered (unless ``replace``), TypeError for a factory
    that is not callable or has an option without a default.
    """
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ValueError(f"allocator name must be letters, digits and _ . + - (no ':', ',', '=' or space), "
                         f"got {name!r}")
    if (name in _FACTORIES or name in _LAZY) and not replace:
        raise ValueError(f"an allocator named {name!r} is registered already; pass replace=True to replace it")
    problem = _factory_problem(factory)
    if problem:
        raise TypeError(f"allocator {name!r}: {problem}")
    _FACTORIES[name] = (factory, factory)


@dataclass(frozen=True)
class AllocatorOption:
    """One keyword option of an allocator: ``name``, its ``default``, its ``unit`` ("1":
    dimensionless; "": not a quantity, or not documented) and a one-line ``description``."""

    name: str
    default: object
    unit: str
    description: str


def available_allocators() -> list[str]:
    """Sorted names of the registered allocators (built in, and :func:`register_allocator`'s)."""
    return sorted(_FACTORIES.keys() | _LAZY.keys())


def allocator_options(name: str) -> list[AllocatorOption]:
    """The options ``get_allocator(name, ...)`` takes, in signature order, with their
    defaults, units and descriptions; ``name`` a registered name or ``MODULE:ATTRIBUTE``.
    Raises :class:`AllocatorNotFound`."""
    factory, cls = _lookup(name)
    docs = getattr(cls, "OPTION_DOCS", {})
    return [AllocatorOption(p.name, p.default, *docs.get(p.name, ("", "")))
            for p in _keyword_options(factory)]


def parse_spec(text: str) -> tuple[str, dict]:
    """A spec (see the module docstring) -> (name, options): ``NAME[:KEY=VALUE,...]`` gives
    the registered name, ``MODULE:ATTRIBUTE[:KEY=VALUE,...]`` the name
    ``"MODULE:ATTRIBUTE"``.

    Values are read as int, float, true/false, none (or null), else kept as text;
    whitespace around names, keys and values is dropped. Raises :class:`ProblemError`
    naming the spec for an item without ``=``, an empty key or a repeated key (the name
    is checked by :func:`get_allocator`).
    """
    text = str(text)
    head, _, rest = text.partition(":")
    attribute, _, after = rest.partition(":")
    imported = _is_module_path(head.strip()) and attribute.strip().isidentifier()
    name, rest = (f"{head.strip()}:{attribute.strip()}", after) if imported else (head.strip(), rest)
    options: dict = {}
    for item in filter(None, (part.strip() for part in rest.split(","))):
        key, sep, value = (part.strip() for part in item.partition("="))
        if not sep or not key:
            hint = (" (an imported allocator's options follow a second ':', "
                    "MODULE:ATTRIBUTE:KEY=VALUE,...)" if _is_module_path(name) else "")
            raise ProblemError(f"allocator spec {text!r}: option {item!r} is not KEY=VALUE{hint}")
        if key in options:
            raise ProblemError(f"allocator spec {text!r} sets option {key!r} twice")
        options[key] = _parse_value(value)
    return name, options


def get_allocator(spec: str, **options) -> Allocator:
    """A new allocator instance (own warm-start state) for ``spec``: a registered name,
    ``NAME:KEY=VALUE,...``, or ``MODULE:ATTRIBUTE[:KEY=VALUE,...]`` (see
    :func:`parse_spec`), with ``options`` on top.

    Raises :class:`AllocatorNotFound` listing the known names (or naming the module or
    attribute that is not there); MissingDependency when the module imports a package
    that is not installed; ProblemError for an option set both in the spec and as a
    keyword, a bad option value, or a factory that is not one (not callable, an option
    without a default, an object without ``allocate``/``allocate_batch``/``reset``); a
    TypeError naming an option the allocator does not take; SolverNotFound for an
    unknown or uninstalled ``solver``.
    """
    name, spec_options = parse_spec(spec) if isinstance(spec, str) else (spec, {})
    twice = sorted(set(spec_options) & set(options))
    if twice:
        raise ProblemError(f"option {', '.join(map(repr, twice))} given both in the allocator "
                           f"spec {spec!r} and as a keyword argument; give it once")
    options = spec_options | options
    factory, _ = _lookup(name)
    try:  # the options against the signature, so a TypeError inside is not one of them
        inspect.signature(factory).bind(**options)
    except TypeError as exc:
        names = ", ".join(p.name for p in _keyword_options(factory))
        raise TypeError(f"allocator {name!r} got an unexpected option: {exc}. "
                        f"It takes: {names or 'no options'}") from None
    allocator = factory(**options)
    missing = [m for m in _METHODS if not callable(getattr(allocator, m, None))]
    if missing:
        raise ProblemError(f"allocator {name!r} built a {type(allocator).__name__} without "
                           f"{', '.join(missing)}; an allocator has {', '.join(_METHODS)} "
                           "(footforce.allocation.Allocator)")
    return allocator


#: the options recommended for an allocator in a control loop (docs/allocation.md, "In a
#: controller"): on a tick whose wrench the constraints cannot meet, the soft-equilibrium
#: QP's forces -- admissible (fz bounds, friction, torque limits kept), the wrench met as
#: closely as they allow, status FALLBACK_SOFT -- instead of zero forces (the default
#: ``None``, which reports and benchmarks keep so that a failure is seen), the last good
#: forces (``previous``: stale, and none when the stance changes) or the closed form
#: (``closed-form``: constraints ignored, the feet may pull or slip)
CONTROLLER_OPTIONS = {"fallback": "soft"}


def controller_allocator(spec: str = "qp-force", **options) -> Allocator:
    """A new allocator for a control loop: ``get_allocator(spec, **options)`` with
    :data:`CONTROLLER_OPTIONS` (``fallback="soft"``) where neither the spec nor
    ``options`` sets them, e.g. ``controller_allocator()`` or
    ``controller_allocator("qp-torque:cone=cone", solver="qoco")``.

    Raises :class:`ProblemError` for an allocator without a ``fallback`` option (the
    closed forms, whose forces ignore the constraints, and ``min-abs-power``), and what
    :func:`get_allocator` raises.
    """
    name, spec_options = parse_spec(spec) if isinstance(spec, str) else (spec, {})
    listed = {option.name for option in allocator_options(name)}
    missing = sorted(set(CONTROLLER_OPTIONS) - listed)
    if missing:
        raise ProblemError(f"controller_allocator({spec!r}): {name!r} has no option "
                           f"{', '.join(map(repr, missing))}, which a control loop needs; "
                           "give a qp-* allocator (qp-force, qp-torque, qp-power, qp-joule)")
    given = spec_options.keys() | options.keys()
    return get_allocator(spec, **{key: value for key, value in CONTROLLER_OPTIONS.items()
                                  if key not in given}, **options)


def _lookup(name: str):
    """(factory, the object whose OPTION_DOCS describe its options) of a registered name
    or a ``MODULE:ATTRIBUTE`` reference."""
    entry = _FACTORIES.get(name) if isinstance(name, str) else None
    if entry is None and isinstance(name, str) and name in _LAZY:  # a built-in's first use
        module, attribute, objective = _LAZY[name]
        cls = getattr(importlib.import_module(module), attribute)
        entry = _FACTORIES[name] = (cls if objective is None else partial(cls, objective), cls)
    if entry is not None:
        return entry
    if isinstance(name, str) and ":" in name:
        factory = _import_factory(name)
        return factory, factory
    raise AllocatorNotFound(
        f"no allocator named {name!r}; known: {', '.join(available_allocators())} "
        "(or MODULE:ATTRIBUTE for a class or factory of your own)"
    )


def _import_factory(reference: str):
    """The class or factory ``MODULE:ATTRIBUTE`` names, checked (:func:`_factory_problem`)."""
    module_name, _, attribute = reference.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name is None or not (module_name == exc.name or module_name.startswith(exc.name + ".")):
            raise MissingDependency(f"allocator {reference!r}: its module {module_name!r} imports "
                                    f"{exc.name!r}, which is not installed") from exc
        raise AllocatorNotFound(f"allocator {reference!r}: no module {exc.name!r} on the import path "
                                "(installed, on PYTHONPATH, or in the current folder of the footforce "
                                "command)") from None
    factory = getattr(module, attribute, None)
    if factory is None:
        raise AllocatorNotFound(f"allocator {reference!r}: module {module_name!r} ({module.__file__}) "
                                f"has no attribute {attribute!r}")
    problem = _factory_problem(factory)
    if problem:
        raise ProblemError(f"allocator {reference!r}: {problem}")
    return factory


def _factory_problem(factory) -> str:
    """Why ``factory`` cannot make allocators ("" if it can): not callable, or an option
    without a default (every option needs one: a spec may give none)."""
    if not callable(factory):
        return f"{factory!r} is not a class or factory (not callable)"
    try:
        required = [p.name for p in _keyword_options(factory) if p.default is inspect.Parameter.empty]
    except (TypeError, ValueError) as exc:
        return f"the signature of {factory!r} cannot be read: {exc}"
    if required:
        return f"option {', '.join(map(repr, required))} has no default; every option needs one"
    return ""


def _is_module_path(text: str) -> bool:
    """Whether ``text`` is a dotted path of Python identifiers (``pkg.module``)."""
    return all(part.isidentifier() for part in text.split("."))


def _keyword_options(factory) -> list[inspect.Parameter]:
    """The parameters an option can set: keyword-only, or positional-or-keyword (a class's
    ``__init__(self, damping=0.0)``); ``*args`` and ``**kwargs`` are not listed."""
    parameters = inspect.signature(factory).parameters.values()
    kinds = (inspect.Parameter.KEYWORD_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
    return [p for p in parameters if p.kind in kinds]


def _parse_value(text: str):
    """A spec value: int, float, bool (true/false), None (none/null), else the text."""
    low = text.lower()
    if low in ("none", "null"):
        return None
    if low in ("true", "false"):
        return low == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text
