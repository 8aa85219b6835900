"""Allocator specs and options: ``parse_spec``, ``get_allocator("NAME:KEY=VALUE")`` and
``allocator_options``, the one source of the command line's specs and listings."""

import dataclasses
import inspect

import pytest

from footforce.allocation import (AllocatorOption, allocator_options, available_allocators,
                                  get_allocator, parse_spec)
from footforce.allocation.closed_form import ClosedFormAllocator
from footforce.allocation.lp import MinAbsPowerAllocator
from footforce.allocation.qp import QPAllocator
from footforce.allocation.solvers import exact_cone_solver
from footforce.benchmarks.specs import AllocatorSpec
from footforce.errors import AllocatorNotFound, ProblemError


@pytest.mark.parametrize("text, expected", [
    ("qp-force", ("qp-force", {})),
    ("  min-power  ", ("min-power", {})),
    ("qp-force:", ("qp-force", {})),
    ("qp-force:cone=cone", ("qp-force", {"cone": "cone"})),
    ("qp-power: eps = 1e-6 , wrench_weight=1000,", ("qp-power", {"eps": 1e-6, "wrench_weight": 1000})),
    ("x:a=3,b=-2.5,c=true,d=FALSE,e=none,f=Null,g=daqp,h=inf",
     ("x", {"a": 3, "b": -2.5, "c": True, "d": False, "e": None, "f": None, "g": "daqp",
            "h": float("inf")})),
    ("x:a=", ("x", {"a": ""})),
])
def test_parse_spec_reads_names_and_typed_values(text, expected):
    name, options = parse_spec(text)
    assert (name, options) == expected
    assert [type(v) for v in options.values()] == [type(v) for v in expected[1].values()]


@pytest.mark.parametrize("text, message", [
    ("qp-force:cone=cone,cone=pyramid", r"sets option 'cone' twice"),
    ("qp-force:cone", r"option 'cone' is not KEY=VALUE"),
    ("qp-force:=3", r"option '=3' is not KEY=VALUE"),
    ("qp-force:eps=1,solver=daqp,eps=2", r"'eps' twice"),
])
def test_parse_spec_refuses_bad_items_by_name(text, message):
    with pytest.raises(ProblemError, match=message):
        parse_spec(text)
    with pytest.raises(ProblemError, match=message):  # the command line's parser is this one
        AllocatorSpec.parse(text)


def test_the_exact_cone_defaults_to_clarabel_where_qoco_is_not_installed(monkeypatch):
    from footforce.allocation import solvers

    monkeypatch.setitem(solvers._installed, "qoco", None)  # as on Linux on ARM (no wheel)
    assert get_allocator("qp-force", cone="cone").solver == "clarabel"
    assert get_allocator("qp-force").solver == "daqp"


def test_get_allocator_takes_a_spec():
    exact = get_allocator("qp-force:cone=cone")
    assert (exact.cone, exact.solver) == ("cone", exact_cone_solver())  # qoco where installed
    soft = get_allocator("qp-torque:equilibrium=soft,wrench_weight=100", solver="osqp")
    assert soft.solver == "osqp" and soft.equilibrium == "soft" and soft.wrench_weight == 100.0
    assert get_allocator("min-power:eps=1e-6").eps == 1e-6
    assert AllocatorSpec.parse("qp-force:cone=cone,solver=clarabel").options == (
        ("cone", "cone"), ("solver", "clarabel"))


def test_an_option_in_the_spec_and_as_keyword_is_a_conflict():
    with pytest.raises(ProblemError, match=r"option 'cone' given both in the allocator spec "
                                           r"'qp-force:cone=cone' and as a keyword"):
        get_allocator("qp-force:cone=cone", cone="pyramid")
    with pytest.raises(ProblemError, match=r"'cone', 'solver'"):
        get_allocator("qp-force:solver=clarabel,cone=cone", cone="cone", solver="clarabel")


def test_spec_errors_name_the_allocator_or_option():
    with pytest.raises(AllocatorNotFound, match=r"no allocator named 'qp-forse'"):
        get_allocator("qp-forse:cone=cone")
    with pytest.raises(AllocatorNotFound, match=r"no allocator named ''"):
        get_allocator(":cone=cone")
    with pytest.raises(TypeError, match=r"kone.*It takes: solver, cone, equilibrium"):
        get_allocator("qp-force:kone=cone")
    with pytest.raises(ProblemError, match=r"cone must be one of .*'circle'"):
        get_allocator("min-abs-power:cone=circle")


OWNERS = {"min-force": ClosedFormAllocator, "min-torque": ClosedFormAllocator,
          "min-power": ClosedFormAllocator, "qp-force": QPAllocator, "qp-torque": QPAllocator,
          "qp-power": QPAllocator, "min-abs-power": MinAbsPowerAllocator,
          "min-joule": ClosedFormAllocator, "qp-joule": QPAllocator}


@pytest.mark.parametrize("name", available_allocators())
def test_allocator_options_are_the_signature_with_units_and_descriptions(name):
    options = allocator_options(name)
    assert all(isinstance(o, AllocatorOption) for o in options)
    parameters = inspect.signature(OWNERS[name]).parameters
    assert {o.name: o.default for o in options} == {
        p: parameters[p].default for p in [o.name for o in options]}  # the class's defaults
    for option in options:
        assert option.description and isinstance(option.unit, str)
        get_allocator(name, **{option.name: option.default})  # every default is accepted
    for option in options:
        with pytest.raises(dataclasses.FrozenInstanceError):
            option.default = 0


def test_allocator_options_listing():
    table = {name: {o.name: (o.default, o.unit) for o in allocator_options(name)}
             for name in available_allocators()}
    assert table["min-force"] == table["min-torque"] == table["min-joule"] == {}
    assert table["min-power"] == {"eps": (1e-8, "rad^2/s^2")}
    assert table["min-abs-power"] == {"cone": ("pyramid", "")}
    assert table["qp-force"] == table["qp-torque"] == table["qp-power"] == table["qp-joule"] == {
        "solver": (None, ""), "cone": ("pyramid", ""), "equilibrium": ("hard", ""),
        "eps": (1e-8, "rad^2/s^2"), "wrench_weight": (1e6, "1"),
        "wrench_weights": ((1.0,) * 6, "1 (forces), 1/m^2 (moments)"),
        "force_weight": (0.0, "1"), "smoothing": (0.0, "1"), "fallback": (None, "")}
    # the defaults are what an allocator built without options has
    plain = get_allocator("qp-force")
    assert (plain.cone, plain.fallback, plain.eps, plain.wrench_weight) == (
        "pyramid", None, 1e-8, 1e6)
    assert plain.equilibrium == "hard" and plain.solver == "daqp"
    with pytest.raises(AllocatorNotFound, match="min-energy"):
        allocator_options("min-energy")
