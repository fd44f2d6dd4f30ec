"""allocenvs.allocation.registry and the package: names, aliases, make_allocator, imports."""

from __future__ import annotations

import ast
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest
from oracles import (
    weighted_pinv,
)
from problems import (
    args_for,
    rov,
)

import allocenvs.allocation.registry as registry
from allocenvs.allocation import (
    ALLOCATOR_ALIASES,
    ALLOCATORS,
    WLS,
    Allocator,
    PseudoInverse,
    RateLimited,
    allocator_class,
    make_allocator,
    register_allocator,
)
from allocenvs.allocation._options import positive_option
from allocenvs.allocation._result import NO_EXTRAS, OPTIMAL

ALL = sorted(ALLOCATORS)


@pytest.fixture
def own_registry(monkeypatch: pytest.MonkeyPatch) -> dict[str, type[Allocator]]:
    """A copy of the registry for the test to change; the real one is untouched."""
    copy = dict(ALLOCATORS)
    monkeypatch.setattr(registry, "ALLOCATORS", copy)
    return copy


class Overshoot(Allocator):
    """A user's allocator: ``gain`` times the pseudo-inverse, left unclipped on purpose."""

    name: ClassVar[str] = "overshoot_test"
    gain = positive_option(3.0, "Factor on the pseudo-inverse.")
    requires_finite_bounds: ClassVar[bool] = False

    def _setup(self) -> None:
        self.P = np.linalg.pinv(self.B)

    def _solve(self, nu_d: np.ndarray) -> tuple[np.ndarray, str, int, Mapping[str, Any]]:
        return self.gain * (self.P @ nu_d), OPTIMAL, 0, NO_EXTRAS


def test_a_registered_class_is_built_by_name_and_keeps_the_base_contract(own_registry) -> None:
    assert register_allocator(Overshoot) is Overshoot
    assert own_registry["overshoot_test"] is Overshoot and "overshoot_test" not in ALLOCATORS
    assert allocator_class("overshoot_test") is Overshoot
    p = rov()
    alloc = make_allocator("overshoot_test", p.B, p.u_min, p.u_max, gain=2.0)
    assert type(alloc) is Overshoot and alloc.gain == 2.0
    with pytest.raises(TypeError, match=r"'gian'.*did you mean 'gain'"):
        make_allocator("overshoot_test", p.B, p.u_min, p.u_max, gian=2.0)
    reach = np.abs(p.B) @ np.maximum(np.abs(p.u_min), np.abs(p.u_max))
    rng = np.random.default_rng(80)
    statuses = set()
    for nu_d in p.demands(rng, 10):
        res = alloc(nu_d)
        # the base class clips, forms B u and the metrics, and decides "met"
        u = np.clip(2.0 * np.linalg.pinv(p.B) @ nu_d, p.u_min, p.u_max)
        np.testing.assert_allclose(res.u, u, atol=1e-12)
        np.testing.assert_allclose(res.nu, p.B @ u, atol=1e-12)
        vce = float(np.linalg.norm(nu_d - p.B @ u))
        assert res.vce == pytest.approx(vce, abs=1e-12)
        assert res.attained == (vce <= 1e-9 * np.linalg.norm(reach))
        assert res.status == ("optimal" if res.attained else "saturated")
        statuses.add(res.status)
    # gain 1 meets an attainable demand inside the box (the pseudo-inverse is exact there)
    one = make_allocator("overshoot_test", p.B, p.u_min, p.u_max, gain=1.0)
    nu_d = p.B @ (np.linalg.pinv(p.B) @ (p.B @ np.array([1.0, -2.0, 3.0, 0.5])))
    assert one(nu_d).status == "optimal"
    assert statuses == {"saturated"}  # gain 2 overshoots every demand the rov draws
    # the demand policy: beyond 1e9 times the range, the direction scaled to the limit
    assert alloc.demand_limit == pytest.approx(1e9 * reach.max())
    big = alloc(np.array([1e300, -1e300, 0.0]))
    np.testing.assert_array_equal(big.u, alloc(np.array([1.0, -1.0, 0.0]) * alloc.demand_limit).u)
    # rate limits wrap it like any registered method
    limited = make_allocator(
        "overshoot_test", p.B, p.u_min, p.u_max, rate_min=-1.0, rate_max=1.0, dt=0.1
    )
    assert isinstance(limited, RateLimited) and isinstance(limited.inner, Overshoot)


@pytest.mark.parametrize("taken", ["none", "wls", "pinv"])
def test_registering_a_taken_name_is_an_error_naming_it(own_registry, taken: str) -> None:
    """An alias ("none") or an existing name may not be registered again."""
    with pytest.raises(ValueError, match=f"'{taken}'"):
        register_allocator(type("Clash", (Overshoot,), {"name": taken}))
    assert own_registry == ALLOCATORS  # nothing was replaced


def test_replacing_a_name_on_purpose_and_registering_twice(own_registry) -> None:
    mine = type("MyWLS", (Overshoot,), {"name": "wls"})
    assert register_allocator(mine, replace=True) is mine
    assert own_registry["wls"] is mine and allocator_class("wls") is mine
    assert ALLOCATORS["wls"] is WLS  # (the fixture's copy changed, not the real registry)
    own_registry["wls"] = WLS
    assert register_allocator(WLS) is WLS  # the same class again: no error, no change
    assert own_registry == ALLOCATORS


def test_a_class_without_a_name_is_refused(own_registry) -> None:
    with pytest.raises(ValueError, match="Nameless has no registry name"):
        register_allocator(type("Nameless", (Overshoot,), {"name": ""}))
    assert own_registry == ALLOCATORS


def test_allocator_class_by_name_and_alias() -> None:
    assert allocator_class("wls") is WLS
    assert allocator_class("pinv") is PseudoInverse
    assert allocator_class("none") is PseudoInverse  # the alias
    for bad in ("wsl", None, 3):
        with pytest.raises(ValueError, match="unknown allocator"):
            allocator_class(bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="did you mean 'wls'"):
        allocator_class("wsl")


def test_make_allocator_passes_the_options_on() -> None:
    """The options reach the method: pinv with Wu is numpy's weighted pseudo-inverse."""
    p = rov()
    Wu = np.array([1.0, 2.0, 3.0, 4.0])
    alloc = make_allocator("none", p.B, -np.inf, np.inf, Wu=Wu)
    nu_d = np.array([3.0, -1.0, 0.5])
    np.testing.assert_allclose(alloc(nu_d).u, weighted_pinv(p.B, Wu) @ nu_d, atol=1e-12)


def test_registry_names_the_dissertation_methods_and_more() -> None:
    assert {"pinv", "dca", "simplex", "wls", "pdip", "osqp", "sla"} <= set(ALLOCATORS)
    assert {"linf", "cgi", "sequential"} <= set(ALLOCATORS)
    for name, cls in ALLOCATORS.items():
        assert cls.name == name
        assert cls.__module__.startswith("allocenvs.allocation.")
        doc = __import__(cls.__module__, fromlist=["_"]).__doc__
        # one module per method, whose docstring states its problem (or, for the
        # heuristics, its algorithm) in the shared vocabulary
        assert (doc and doc.count("\n") >= 10 and "u_min" in doc) or "nu_d" in doc, name


def test_unknown_name_suggests_nearest() -> None:
    with pytest.raises(ValueError, match=r"unknown allocator 'wsl'.*did you mean 'wls'"):
        make_allocator("wsl", *args_for("wls"))
    with pytest.raises(ValueError, match="simplex"):
        make_allocator("simplx", *args_for("wls"))


def test_allocation_layer_imports_no_gymnasium_and_nothing_above() -> None:
    root = Path(__file__).resolve().parents[1] / "allocenvs" / "allocation"
    forbidden = ("gymnasium", "allocenvs.envs", "allocenvs.plants", "allocenvs.agents", "scripts",
                 "torch")  # fmt: skip
    for path in root.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                assert not name.startswith(forbidden), f"{path.name} imports {name}"


def test_pinv_is_the_name_and_none_its_alias() -> None:
    p = rov()
    assert "pinv" in ALLOCATORS and "none" not in ALLOCATORS
    assert ALLOCATOR_ALIASES == {"none": "pinv"}  # the only alias
    assert type(make_allocator("none", p.B, p.u_min, p.u_max)) is ALLOCATORS["pinv"]
    with pytest.raises(ValueError, match="did you mean 'pinv'"):
        make_allocator("pinvv", p.B, p.u_min, p.u_max)
    with pytest.raises(ValueError, match="did you mean 'none'"):
        make_allocator("nonee", p.B, p.u_min, p.u_max)


def test_a_name_with_no_close_match_is_a_value_error_without_a_hint() -> None:
    with pytest.raises(ValueError, match=r"^unknown allocator 'zzzz' Known: cgi, dca") as err:
        allocator_class("zzzz")
    assert "did you mean" not in str(err.value)


@pytest.mark.parametrize("bad", [["pinv"], {"pinv": 1}, {"wls"}])
def test_an_unhashable_name_is_a_value_error(bad) -> None:
    """Not a name at all: the ValueError of an unknown name (not the TypeError of a dict)."""
    with pytest.raises(ValueError, match="unknown allocator"):
        allocator_class(bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown allocator"):
        make_allocator(bad, *args_for("pinv"))  # type: ignore[arg-type]
